"""Per-iteration Parquet log. Column names are documented in docs/log.md.

The control thread only copies numbers into a preallocated float64 block; every ``flush_every``
rows the block is handed to a writer thread, which turns it into one Parquet row group and writes
it; the control thread takes a recycled block and goes on (the writer's Python part, ~1 ms per
block, is the only time it competes for the GIL). The file is complete once closed: the controller
closes it on every exit it sees (end, exception, Ctrl+C, SIGTERM), and a log still open when the
interpreter exits is closed then. A hard kill (SIGKILL, power loss) leaves no Parquet footer and
the file cannot be read.
"""

from __future__ import annotations

import atexit
import queue
import threading
import weakref
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

_OPEN: weakref.WeakSet[ParquetLog] = weakref.WeakSet()


@atexit.register
def _close_open_logs() -> None:
    for log in list(_OPEN):
        log.close()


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
        self._schema = pa.schema(
            [pa.field(c, pa.float64()) for c in columns],
            metadata={k.encode(): v.encode() for k, v in (metadata or {}).items()},
        )
        self._writer: pq.ParquetWriter | None = pq.ParquetWriter(str(self.path), self._schema)
        pa.array(np.zeros(1))  # pyarrow's first conversion sets itself up (~45 ms): here, not mid-run
        self._flush_every = flush_every
        self._buffer = np.zeros((flush_every, len(columns)))
        self._rows = 0
        self._free: queue.SimpleQueue[np.ndarray] = queue.SimpleQueue()  # blocks the writer is done with
        self._full: queue.SimpleQueue[tuple[np.ndarray, int] | None] = queue.SimpleQueue()
        self._error: BaseException | None = None
        self.rows_written = 0  # rows in the file so far (updated by the writer thread)
        self._thread = threading.Thread(target=self._write_blocks, name="taskqp-log", daemon=True)
        self._thread.start()
        _OPEN.add(self)

    def row(self) -> np.ndarray:
        """The next row to fill in place (a view into the block); hands a full block to the writer."""
        if self._rows == self._flush_every:
            self.flush()
        row = self._buffer[self._rows]
        self._rows += 1
        return row

    def flush(self) -> None:
        """Hand the rows filled so far to the writer thread (one row group) without waiting for it."""
        if self._error is not None:
            raise self._error
        if self._rows == 0 or self._writer is None:
            return
        self._full.put((self._buffer, self._rows))
        try:
            self._buffer = self._free.get_nowait()
        except queue.Empty:  # the writer still holds every block: one more (~flush_every × columns × 8 B)
            self._buffer = np.zeros((self._flush_every, len(self.columns)))
        self._rows = 0

    def close(self) -> None:
        """Write every row, wait for the writer and close the file; safe to call twice."""
        if self._writer is None:
            return
        try:
            self.flush()
        finally:
            self._full.put(None)
            self._thread.join()
            self._writer.close()
            self._writer = None
            _OPEN.discard(self)
        if self._error is not None:
            raise self._error

    def _write_blocks(self) -> None:
        assert self._writer is not None
        while (item := self._full.get()) is not None:
            block, rows = item
            if self._error is None:
                try:
                    columns = np.ascontiguousarray(block[:rows].T)  # one copy; each column then zero-copy
                    table = pa.Table.from_arrays([pa.array(c) for c in columns], schema=self._schema)
                    self._writer.write_table(table)
                    self.rows_written += rows
                except BaseException as exc:  # e.g. disk full: raised to the control thread
                    self._error = exc
            self._free.put(block)
