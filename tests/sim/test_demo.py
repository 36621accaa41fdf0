"""`taskqp demo`: runs end to end over Zenoh, writes its log and plot, leaves no child process."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

DEMO = [sys.executable, "-m", "taskqp.cli", "demo"]


def robot_processes() -> set[int]:
    """PIDs of `taskqp sim` processes whose parent is this test's child (found through /proc)."""
    pids = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"taskqp.cli" in cmdline and b"sim" in cmdline and b"--lockstep" in cmdline:
                pids.add(int(entry.name))
    return pids


def test_demo_runs_and_cleans_up(tmp_path: Path) -> None:
    before = robot_processes()
    result = subprocess.run([*DEMO, "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "demo.png").stat().st_size > 10_000
    table = pq.read_table(tmp_path / "demo.parquet")
    t = np.asarray(table["t"])
    assert table.num_rows == round(7.0 / 0.012) and table["solver.ok"].to_numpy().all()
    # The 10 N outward push (3.0–4.5 s) shows in the encoder of the shoulder roll, as measured.
    error = np.asarray(table["q_d.LShoulderRoll"]) - np.asarray(table["q.LShoulderRoll"])
    before_push = np.abs(error[(t > 2.6) & (t < 3.0)]).max()
    during_push = np.abs(error[(t > 3.3) & (t < 4.4)]).min()
    assert during_push > before_push + np.radians(2.0), (before_push, during_push)
    assert robot_processes() <= before, "the robot process outlived the demo"


def test_ctrl_c_stops_demo_and_robot(tmp_path: Path) -> None:
    before = robot_processes()
    demo = subprocess.Popen(
        [*DEMO, "--out", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 60
    while not (robot_processes() - before) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert robot_processes() - before, "the demo did not start its robot process"
    time.sleep(1.0)
    demo.send_signal(signal.SIGINT)
    _, err = demo.communicate(timeout=30)
    assert demo.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert robot_processes() <= before, "the robot process outlived the demo"
    assert pq.read_table(tmp_path / "demo.parquet").num_rows > 0  # what was logged is kept, readable
