"""Per-iteration Parquet log. Column names are documented in docs/log.md.

Rows are buffered in a preallocated float64 block and written as one Parquet row group every
``flush_every`` iterations, so the hot path only copies numbers. The file is complete once closed:
the controller closes it on every exit it sees (end, exception, Ctrl+C, SIGTERM); a hard kill
(SIGKILL, power loss) leaves no Parquet footer and the file cannot be read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


class ParquetLog:
    """Fixed columns, float64 values, one row per control iteration."""

    def __init__(
        self,
        path: str | Path,
        columns: list[str],
        flush_every: int = 500,
        metadata: dict[str, str] | None = None,
    ) -> None:
        if len(set(columns)) != len(columns):
            dup = sorted({c for c in columns if columns.count(c) > 1})
            raise ValueError(f"duplicate log columns: {dup}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns = columns
        self.index = {name: i for i, name in enumerate(columns)}
        self._buffer = np.zeros((flush_every, len(columns)))
        self._rows = 0
        schema = pa.schema(
            [pa.field(c, pa.float64()) for c in columns],
            metadata={k.encode(): v.encode() for k, v in (metadata or {}).items()},
        )
        self._schema = schema
        self._writer: pq.ParquetWriter | None = pq.ParquetWriter(str(self.path), schema)
        self.rows_written = 0

    def row(self) -> np.ndarray:
        """The next row to fill in place (a view into the buffer); flushes when the buffer is full."""
        if self._rows == self._buffer.shape[0]:
            self.flush()
        row = self._buffer[self._rows]
        self._rows += 1
        return row

    def flush(self) -> None:
        if self._rows == 0 or self._writer is None:
            return
        block = self._buffer[: self._rows]
        table = pa.Table.from_arrays(
            [pa.array(block[:, i]) for i in range(block.shape[1])], schema=self._schema
        )
        self._writer.write_table(table)
        self.rows_written += self._rows
        self._rows = 0

    def close(self) -> None:
        """Write what is buffered and close the file; safe to call twice."""
        self.flush()
        if self._writer is not None:
            self._writer.close()
            self._writer = None
