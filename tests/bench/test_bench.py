"""`taskqp bench` on one tiny case: the JSON's schema, and that its figures are the measured ones."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from taskqp.cli import main
from taskqp.controller import STAGES


def test_bench_writes_measured_figures(tmp_path: Path) -> None:
    steps = 40
    code = main(
        [
            "bench",
            "--steps",
            str(steps),
            "--cases",
            "pepper_arm_10pairs",
            "--no-peers",
            "--no-link",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    report = json.loads((tmp_path / "bench.json").read_text())
    assert set(report) >= {"machine", "cases", "peers"}
    assert set(report["peers"]) == {"tsid", "pink"}
    assert report["machine"]["cores"] >= 1
    case = report["cases"]["pepper_arm_10pairs"]
    assert set(case) >= {"median_us", "p99_us", "max_us", "floor_median_us", "stages"}
    assert (case["dof"], case["pairs"], case["steps"]) == (4, 10, steps)
    assert set(case["stages"]) == set(STAGES)

    # The step figures are the statistics of the samples taken, one per step...
    samples = np.load(tmp_path / "samples" / "pepper_arm_10pairs.npz")
    assert samples["step_us"].shape == (steps,)
    assert case["median_us"] == np.median(samples["step_us"])
    assert case["max_us"] == np.max(samples["step_us"])
    assert case["floor_median_us"] == np.median(samples["floor_us"])
    assert case["ratio"] == case["median_us"] / case["floor_median_us"]
    # ...and the stages are what the controller itself logged at each step.
    log = pq.read_table(tmp_path / "logs" / "pepper_arm_10pairs.parquet")
    assert log.num_rows == steps
    for stage in ("kinematics", "assemble", "solve", "dynamics"):
        logged = np.asarray(log[f"time.{stage}"])
        assert case["stages"][stage]["median_us"] == np.median(logged), stage
        assert logged.min() > 0.0, stage
    # Every stage took time, and the whole step at least as long as its stages.
    assert np.all(samples["step_us"] >= sum(samples[s] for s in STAGES if s != "log") - 1e-9)

    # The floor replays the same trajectory: its solver, warm-started the same way, finds exactly the
    # controller's q̈ at every step (a frozen problem re-solved on its own answer would not).
    assert case["solution_gap"] < 1e-9
    assert case["solver_failures"] == 0
    assert case["floor_stages"]["distances"] > 0.0  # the pairs' coal distances were computed
