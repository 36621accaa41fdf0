"""Shards and manifest: a killed collection keeps every listed shard readable; bad datasets are refused
with one line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from taskqp.errors import ConfigError
from taskqp_plugins.observer.dataset import MANIFEST, Manifest, read_dataset, read_manifest, write_shard


def _start_collection(out: Path) -> subprocess.Popen[bytes]:
    command = [sys.executable, "-m", "taskqp.cli", "observer", "collect", "--out", str(out), "--no-progress"]
    command += ["--duration", "600", "--workers", "2", "--shard-seconds", "0.5"]
    quiet = subprocess.DEVNULL
    return subprocess.Popen(command, start_new_session=True, stdout=quiet, stderr=subprocess.PIPE)


def _wait_for_shards(out: Path, count: int, process: subprocess.Popen[bytes], timeout: float = 240) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.poll() is None, process.stderr.read().decode() if process.stderr else ""
        if (out / MANIFEST).exists() and len(read_manifest(out)["shards"]) >= count:
            return
        time.sleep(0.2)
    raise AssertionError(f"fewer than {count} shards after {timeout} s")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _check_readable(out: Path) -> None:
    manifest = read_manifest(out)
    table, _ = read_dataset(out)
    assert table.num_rows == sum(s["rows"] for s in manifest["shards"]) > 0
    for shard in manifest["shards"]:
        assert pq.read_metadata(out / shard["file"]).num_rows == shard["rows"]


def test_killed_collection_keeps_complete_shards_readable(tmp_path: Path) -> None:
    out = tmp_path / "data"
    process = _start_collection(out)
    try:
        _wait_for_shards(out, 4, process)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # collector, workers and robot processes at once
        process.wait(30)
    _check_readable(out)


def test_orphaned_workers_and_robots_stop_when_the_collector_is_killed(tmp_path: Path) -> None:
    out = tmp_path / "data"
    process = _start_collection(out)
    try:
        _wait_for_shards(out, 2, process)
        os.kill(process.pid, signal.SIGKILL)  # the collector alone
        process.wait(30)
        deadline = time.monotonic() + 60
        while _group_alive(process.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _group_alive(process.pid), "workers or robot processes outlived the collector"
    finally:
        if _group_alive(process.pid):
            os.killpg(process.pid, signal.SIGKILL)
    _check_readable(out)


def test_manifest_lists_shards_in_worker_order(tmp_path: Path) -> None:
    manifest = Manifest.create(tmp_path, joints=["J"])
    names = ["episode", "k", "q_d.J"]
    for worker, index, start in ((1, 0, 100), (0, 0, 0), (0, 1, 3)):
        data = {"episode": np.full(3, worker), "k": np.arange(start, start + 3), "q_d.J": np.zeros(3)}
        name = f"shard-w{worker:02d}-{index:05d}.parquet"
        rows = write_shard(tmp_path, name, data, names)
        manifest.add_shard({"file": name, "rows": rows, "seed": 0, "worker": worker, "index": index})
    table, data = read_dataset(tmp_path)
    assert np.asarray(table["k"]).tolist() == [0, 1, 2, 3, 4, 5, 100, 101, 102]
    assert str(table.schema.field("k").type) == "int64"
    assert json.loads((tmp_path / MANIFEST).read_text()) == data
    assert not list(tmp_path.glob(".*tmp"))  # nothing half-written left behind
    with pytest.raises(ConfigError, match="choose an empty --out"):
        Manifest.create(tmp_path)


def test_bad_datasets_are_refused_with_one_line(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no dataset manifest"):
        read_dataset(tmp_path)
    (tmp_path / MANIFEST).write_text("{nope")
    with pytest.raises(ConfigError, match="not JSON"):
        read_dataset(tmp_path)
    (tmp_path / MANIFEST).write_text(json.dumps({"format": 99, "shards": []}))
    with pytest.raises(ConfigError, match=r"format: dataset format 99, 1 expected"):
        read_dataset(tmp_path)
    (tmp_path / MANIFEST).write_text(json.dumps({"format": 1, "shards": []}))
    with pytest.raises(ConfigError, match="no shards yet") as info:
        read_dataset(tmp_path)
    assert "\n" not in str(info.value)


def test_ctrl_c_stops_the_collection_keeping_its_shards(tmp_path: Path) -> None:
    """Ctrl+C reaches the whole process group (collector, workers, robots): exit 130, one line."""
    out = tmp_path / "data"
    process = _start_collection(out)
    try:
        _wait_for_shards(out, 2, process)
        os.killpg(process.pid, signal.SIGINT)
        _, err = process.communicate(timeout=60)
        assert process.returncode == 130, err
        lines = err.decode().strip().splitlines()
        assert len(lines) == 1 and "interrupted" in lines[0] and "complete shards kept" in lines[0], lines
        deadline = time.monotonic() + 30
        while _group_alive(process.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _group_alive(process.pid)
    finally:
        if _group_alive(process.pid):
            os.killpg(process.pid, signal.SIGKILL)
    _check_readable(out)
