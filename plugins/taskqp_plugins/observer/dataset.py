"""Observer datasets on disk: Parquet shards plus ``manifest.json`` (layout in docs/observer.md).

Shards are written whole to a temporary name and renamed; the manifest lists only complete shards and
is itself replaced atomically after each one, so a killed collection keeps every shard it listed
readable, and loses at most the shards under way.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from taskqp.errors import ConfigError

FORMAT = 1
MANIFEST = "manifest.json"
PER_JOINT = (
    *("q_d", "qdot_d", "qddot_d", "tau_d", "q", "eps", "tau_ext", "tau_act", "saturated"),
    *("q_true", "qdot_true"),  # truth at the reading's cycle, for the momentum-observer oracle
)
INT_COLUMNS = ("episode", "k", "push_id")
BOOL_COLUMNS = ("contact", "self_contact")
EPISODES_PER_WORKER = 1_000_000  # worker w numbers its episodes from w · this: ids never clash


def worker_of(episode: np.ndarray) -> np.ndarray:
    """The worker that recorded each row, from its episode id."""
    return np.asarray(episode) // EPISODES_PER_WORKER


def columns(arm_joints: Sequence[str]) -> list[str]:
    """The shard columns, in order."""
    out = ["episode", "k", "t"]
    for kind in PER_JOINT:
        out += [f"{kind}.{j}" for j in arm_joints]
    return [*out, "contact", "self_contact", "push_id", "push_force", "push_link"]


def _field(name: str) -> pa.Field:
    if name in INT_COLUMNS:
        return pa.field(name, pa.int64())
    if name in BOOL_COLUMNS or name.startswith("saturated."):
        return pa.field(name, pa.bool_())
    if name == "push_link":
        return pa.field(name, pa.string())
    return pa.field(name, pa.float64())


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_shard(directory: Path, name: str, data: Mapping[str, Any], names: Sequence[str]) -> int:
    """Write one shard (columns ``names`` from ``data``) atomically; returns its row count."""
    schema = pa.schema([_field(n) for n in names])
    table = pa.Table.from_arrays(
        [pa.array(np.asarray(data[n]), type=schema.field(n).type) for n in names], schema=schema
    )
    tmp = directory / f".{name}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, directory / name)
    return table.num_rows


class Manifest:
    """The dataset's description; :meth:`save` rewrites it atomically."""

    def __init__(self, directory: Path, data: dict[str, Any]) -> None:
        self.directory = directory
        self.data = data

    @classmethod
    def create(cls, directory: Path, **fields: Any) -> Manifest:
        directory.mkdir(parents=True, exist_ok=True)
        if (directory / MANIFEST).exists():
            raise ConfigError(f"{directory / MANIFEST} exists: choose an empty --out directory")
        manifest = cls(directory, {"format": FORMAT, **fields, "shards": []})
        manifest.save()
        return manifest

    def add_shard(self, entry: dict[str, Any]) -> None:
        self.data["shards"].append(entry)
        self.save()

    def save(self) -> None:
        _atomic_write_text(self.directory / MANIFEST, json.dumps(self.data, indent=1) + "\n")


def read_manifest(directory: str | Path) -> dict[str, Any]:
    path = Path(directory) / MANIFEST
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(
            f"{path}: no dataset manifest (collect one with `taskqp observer collect`)"
        ) from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    if data.get("format") != FORMAT:
        raise ConfigError(
            f"dataset format {data.get('format')!r}, {FORMAT} expected", file=str(path), loc=("format",)
        )
    return data


def read_dataset(
    directory: str | Path, columns: Sequence[str] | None = None
) -> tuple[pa.Table, dict[str, Any]]:
    """All shards the manifest lists, as one table (each worker's shards in order, so every episode
    is contiguous), and the manifest."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    shards = sorted(manifest["shards"], key=lambda s: (s["worker"], s["index"]))
    if not shards:
        raise ConfigError(f"{directory / MANIFEST}: the dataset has no shards yet")
    tables = [
        pq.read_table(directory / s["file"], columns=list(columns) if columns else None) for s in shards
    ]
    return pa.concat_tables(tables), manifest
