"""Cost of one simulated Pepper control cycle (12 physics steps), two ways of interpolating the reference.

* ``in-mujoco``: :meth:`SimRobot.step` — the actuator's activation integrates a rate set once per
  cycle, and one ``mj_step(model, data, 12)`` call runs the cycle.
* ``python``: the same model, with the reference written into the activation before each of 12
  ``mj_step`` calls (the straightforward way).

Both follow the same motion (sinusoids on both arms, up to ~2.5 rad/s) and must end in the same state.
Run: ``.venv/bin/python benchmarks/sim_step.py [--cycles N]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from taskqp.robot.module import load_robot_module
from taskqp.sim.config import SimConfig
from taskqp.sim.robot import SimRobot

ROOT = Path(__file__).resolve().parents[1]


def arm_motion(robot: SimRobot, cycles: int) -> np.ndarray:
    """Commands: the default posture with every arm joint swinging at its own frequency."""
    t = np.arange(cycles)[:, None] * robot.control_dt
    q = np.tile(robot.encoders(), (cycles, 1))
    arms = [i for i, n in enumerate(robot.joint_names) if n[0] in "LR" and "Hip" not in n]
    freq = np.linspace(0.4, 0.9, len(arms))  # Hz
    mid = 0.5 * (robot.sim_model.lower[arms] + robot.sim_model.upper[arms])
    amp = np.minimum(0.4 * (robot.sim_model.upper[arms] - robot.sim_model.lower[arms]), 0.6)
    q[:, arms] = mid + amp * np.sin(2 * np.pi * freq * t)
    return q


def python_step(robot: SimRobot, q_command: np.ndarray) -> None:
    """One cycle of :meth:`SimRobot.step`, with the reference interpolated from Python."""
    sm, d, m = robot.sim_model, robot.mj_data, robot.mj_model
    robot._pending.append(np.clip(q_command, sm.lower, sm.upper))
    target = robot._pending.popleft() if len(robot._pending) > robot.config.latency_cycles else robot._ref
    rate = (target - robot._ref) / robot.control_dt
    d.ctrl[: len(rate)] = 0.0
    n = robot._nstep
    for k in range(1, n + 1):
        d.act[sm.actuator_act] = robot._ref + (k / n) * (target - robot._ref) + robot._kd_over_kp * rate
        mujoco.mj_step(m, d)
    robot._ref = target
    robot.cycle += 1
    robot._sample_encoders()


def run(robot: SimRobot, commands: np.ndarray, python: bool) -> np.ndarray:
    """µs per cycle (step + encoder read) along ``commands``, from a reset."""
    robot.reset()
    times = np.empty(len(commands))
    for c, q in enumerate(commands):
        start = time.perf_counter()
        if python:
            python_step(robot, q)
        else:
            robot.step(q)
        robot.encoders()
        times[c] = time.perf_counter() - start
    return times * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=1000, help="cycles per round")
    parser.add_argument("--rounds", type=int, default=5, help="rounds, the two ways alternating")
    args = parser.parse_args()
    robot = SimRobot(load_robot_module("pepper"), SimConfig.load(ROOT / "etc" / "sim" / "pepper.yaml"))
    commands = arm_motion(robot, args.cycles)
    nv, steps = robot.mj_model.nv, robot.config.substeps
    print(f"Pepper, {len(robot.joint_names)} joints with backlash (nv={nv}), {steps} physics steps per cycle")
    ways = {"in-mujoco": False, "python": True}
    samples: dict[str, list[np.ndarray]] = {name: [] for name in ways}
    finals: dict[str, np.ndarray] = {}
    for _ in range(args.rounds):  # alternating, so that load from other processes hits both alike
        for name, python in ways.items():
            samples[name].append(run(robot, commands, python))
            finals[name] = robot.truth().q
    for name, chunks in samples.items():
        us = np.concatenate(chunks)
        med, p99 = np.median(us), np.percentile(us, 99)
        rate = 1e6 / med
        print(f"{name:>10}: median {med:6.1f} µs  p99 {p99:6.1f} µs per cycle  ({rate:5.0f} cycles/s)")
    start = time.perf_counter()
    for _ in range(1000):
        robot.truth()
    print(f"truth(): {(time.perf_counter() - start) * 1e3:.1f} µs per call")
    gap = np.abs(finals["in-mujoco"] - finals["python"]).max()
    print(f"largest difference of the final link angles between the two: {np.degrees(gap):.1e}°")


if __name__ == "__main__":
    main()
