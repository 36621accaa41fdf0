"""`taskqp demo`: both experiments end to end over Zenoh, the table, the figures, the logs; no child
process left behind, also on Ctrl+C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq

from taskqp.experiment.cli import resolve
from taskqp.experiment.config import ExperimentConfig

DEMO = [sys.executable, "-m", "taskqp.cli", "demo"]


def robot_processes(out: Path) -> set[int]:
    """PIDs of `taskqp sim` processes playing a scenario under ``out`` (this test's, found in /proc)."""
    pids = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            mine = any(str(out).encode() in arg for arg in cmdline)
            if b"taskqp.cli" in cmdline and b"sim" in cmdline and mine:
                pids.add(int(entry.name))
    return pids


def test_demo_runs_guided_compliance_and_cleans_up(tmp_path: Path, env: dict[str, str]) -> None:
    result = subprocess.run(
        [*DEMO, "--out", str(tmp_path), "--duration", "8", "--no-video"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert result.returncode == 0, result.stderr
    assert "| detected [%] |" in result.stdout.replace("case | condition | pushes ", "")
    document = json.loads((tmp_path / "metrics.json").read_text())
    conditions = {r["condition"] for r in document["runs"]}
    shipped = ExperimentConfig.load(resolve("guided_compliance"))
    assert conditions == {c.name for c in shipped.conditions} and "stiff arm" in conditions
    for run in document["runs"]:
        assert run["metrics"]["pushes"] >= 2  # pushes from 2 s, 1.5–3 s apart, until 1 s before the end
        assert pq.read_table(run["log"]).num_rows == round(8.0 / 0.012)
    assert (tmp_path / "random_set-points.png").stat().st_size > 10_000
    assert not robot_processes(tmp_path), "a robot process outlived the demo"


def test_ctrl_c_stops_demo_and_robot(tmp_path: Path, env: dict[str, str]) -> None:
    demo = subprocess.Popen(
        [*DEMO, "--out", str(tmp_path), "--experiment", "stop_on_contact", "--no-video"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("seed-0/*/*/log.parquet")) and time.monotonic() < deadline:
        time.sleep(0.05)  # the log opens once the controller has connected
    assert robot_processes(tmp_path), "the demo did not start its robot process"
    (log,) = tmp_path.glob("seed-0/*/*/log.parquet")
    # Past Parquet's 4-byte magic (the file can be seen empty, before the writer put it there), a first
    # row group (log.flush_every steps, or the run's end) reached the disk: it is stepping.
    opened = max(log.stat().st_size, len(b"PAR1"))
    while log.stat().st_size <= opened and time.monotonic() < deadline + 120:
        time.sleep(0.05)
    demo.send_signal(signal.SIGINT)
    _, err = demo.communicate(timeout=30)
    assert demo.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert not robot_processes(tmp_path), "the robot process outlived the demo"
    assert pq.read_table(log).num_rows > 0  # what was logged is kept, readable


def test_demo_retrain_collects_trains_and_runs_with_those_models(tmp_path: Path, env: dict[str, str]) -> None:
    args = ["--experiment", "stop_on_contact", "--duration", "2.0", "--no-video", "--retrain"]
    result = subprocess.run(
        [*DEMO, "--out", str(tmp_path), *args, "--retrain-duration", "60"],
        capture_output=True,
        text=True,
        timeout=900,
        env=env,
    )
    assert result.returncode == 0, result.stderr
    trained = tmp_path / "retrain" / "models"
    card = json.loads((trained / "model_card.json").read_text())
    assert card["dataset"]["rows"] == round(60 / 0.012) and card["paper_defaults"]
    assert f"observer: {trained}" in result.stdout
    assert "training" in result.stderr and "row" in result.stderr  # the progress bars
    document = json.loads((tmp_path / "metrics.json").read_text())
    learned = [r for r in document["runs"] if r["condition"] == "learned observer"]
    assert len(learned) == 3 and all(r["metrics"]["truth_missing"] == 0 for r in learned)
    again = subprocess.run([*DEMO, "--out", str(tmp_path), *args], capture_output=True, text=True, env=env)
    assert again.returncode == 2 and "retrain exists" in again.stderr and "Traceback" not in again.stderr
