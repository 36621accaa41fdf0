"""How much the Parquet log stalls a control step: pepper's step with the log off, then on.

The log hands every ``flush_every`` rows to a writer thread; what remains in the step is copying
the row. Prints median, p99 and max (µs) of the whole step and of its ``log`` stage, both runs,
and the worst step within 5 steps of a hand-over (where a stall would be).

    python benchmarks/log_stall.py [--steps 3000] [--flush-every 500]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from taskqp.config import ControllerConfig
from taskqp.controller import Controller


def run(steps: int, flush_every: int, log: Path | None) -> tuple[np.ndarray, np.ndarray]:
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "tasks": [
                {"type": "posture", "stiffness": 10.0},
                {"type": "position", "name": "hand", "frame": "l_wrist", "stiffness": 20.0, "weight": 50.0},
            ],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
            "log": {"flush_every": flush_every},
        }
    )
    ctrl = Controller(config, log_path=str(log) if log else None)
    ctrl.start()
    hand = ctrl.tasks["hand"]
    centre = np.array([0.15, 0.12, 0.80])  # m, in front of the torso
    total, log_stage = np.zeros(steps), np.zeros(steps)
    for k in range(steps):
        hand.target.translation = centre + 0.12 * np.array([np.cos(k * 0.01), np.sin(k * 0.013), 0.0])
        t0 = time.perf_counter_ns()
        ctrl.step()
        total[k] = (time.perf_counter_ns() - t0) * 1e-3
        log_stage[k] = ctrl.timings["log"]
    ctrl.stop()
    if log is not None:
        assert pq.read_table(log).num_rows == steps
    return total, log_stage


def row(name: str, a: np.ndarray) -> str:
    return f"{name:28s} {np.median(a):8.1f} {np.percentile(a, 99):8.1f} {a.max():9.1f}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--flush-every", type=int, default=500)
    args = parser.parse_args()
    off, _ = run(args.steps, args.flush_every, None)
    with tempfile.TemporaryDirectory() as folder:
        on, log_stage = run(args.steps, args.flush_every, Path(folder) / "log.parquet")
    handovers = np.arange(args.flush_every, args.steps, args.flush_every)
    near = np.unique(np.clip(handovers[:, None] + np.arange(5), 0, args.steps - 1))
    print(f"pepper, {args.steps} steps, a row group every {args.flush_every}")
    print(f"{'(µs)':28s} {'median':>8s} {'p99':>8s} {'max':>9s}")
    print(row("step, log off", off))
    print(row("step, log on", on))
    print(row("  its log stage", log_stage))
    print(row("  steps at a hand-over (+4)", on[near]))
    print(f"worst stall (max step on − p99 step off): {on.max() - np.percentile(off, 99):.1f} µs")


if __name__ == "__main__":
    main()
