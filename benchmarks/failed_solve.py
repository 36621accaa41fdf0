"""Solve times on pepper, panda, talos and the Z1 (a mesh robot), and what a failed solve costs.

For each robot and backend: a controller with joint_limits and self_collision follows random posture
targets (stiffness 400, beyond the limits, new one every 0.5 s); its problems are then solved again
in order by a new backend, timed by the wall clock and by the thread's CPU clock (on a shared
machine the wall clock also counts time other processes took the core). Then the robot's last
problem is made infeasible (two contradictory rows on joint 0) and solved repeatedly, warm after a
good solve each time: the worst time a failed solve takes, and its iterations.

    python benchmarks/failed_solve.py [--steps 2000] [--robots pepper panda talos z1]
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.solver.backends import make_backend
from taskqp.solver.problem import QPProblem

ROBOTS = {"z1": str(Path(__file__).resolve().parents[1] / "tests" / "data" / "z1.yaml")}


def scenario(robot: str, backend: str, steps: int) -> tuple[Controller, list[QPProblem]]:
    """Run the controller; return it and the problem of every step."""
    config = ControllerConfig.model_validate(
        {
            "robot": ROBOTS.get(robot, robot),
            "timestep": 0.01,
            "solver": {"backend": backend},
            "tasks": [{"type": "posture", "stiffness": 400.0}],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
        }
    )
    ctrl = Controller(config)
    ctrl.start()
    lim = ctrl.robot.limits
    span = lim.upper - lim.lower
    rng = np.random.default_rng(1)
    problems = []
    for k in range(steps):
        if k % 50 == 0:
            ctrl.tasks["posture"].set_target(rng.uniform(lim.lower - 0.2 * span, lim.upper + 0.2 * span))
        ctrl.step()
        problems.append(ctrl.qp.problem.copy())
    return ctrl, problems


def replay(ctrl: Controller, problems: list[QPProblem]) -> tuple[np.ndarray, np.ndarray, int]:
    """The run's problems solved again by a new backend, in order (so warm-started the same way):
    wall and CPU time of each solve (µs; CPU time is what the solve costs on an unloaded core), and
    the most iterations. The first solve, which creates the solver, is left out."""
    backend = make_backend(ctrl.config.solver, problems[0].n, problems[0].m)
    wall, cpu, iterations = [], [], 0
    for problem in problems:
        t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        result = backend.solve(problem)
        cpu.append((time.thread_time_ns() - c0) * 1e-3)
        wall.append((time.perf_counter_ns() - t0) * 1e-3)
        iterations = max(iterations, result.iterations)
    return np.array(wall[1:]), np.array(cpu[1:]), iterations


def failed_solves(ctrl: Controller, repeats: int = 50) -> tuple[float, float, int]:
    """The last problem made infeasible, solved right after a good (warm) solve each time: worst wall
    and CPU time (µs), most iterations."""
    good = ctrl.qp.problem.copy()
    bad = good.copy()
    bad.C[:2] = 0.0
    bad.C[:2, 0] = 1.0
    bad.row_lower[:2], bad.row_upper[:2] = [1.0, -1e20], [1e20, -1.0]
    backend = make_backend(ctrl.config.solver, good.n, good.m)
    wall, cpu, iterations = 0.0, 0.0, 0
    for _ in range(repeats):
        backend.solve(good)
        t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        result = backend.solve(bad)
        cpu = max(cpu, (time.thread_time_ns() - c0) * 1e-3)
        wall = max(wall, (time.perf_counter_ns() - t0) * 1e-3)
        assert not result.ok
        iterations = max(iterations, result.iterations)
    return wall, cpu, iterations


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--robots", nargs="+", default=["pepper", "panda", "talos", "z1"])
    parser.add_argument("--backends", nargs="+", default=["proxsuite", "daqp"])
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # relaxation warnings: counted below instead
    print("solve times (µs): wall median / p99 / worst, CPU p99 / worst; iterations; failed steps;")
    print("relaxed rows; then a failed solve's worst wall / CPU time (µs) and iterations")
    for robot in args.robots:
        for backend in args.backends:
            ctrl, problems = scenario(robot, backend, args.steps)
            wall, cpu, iterations = replay(ctrl, problems)
            fail_wall, fail_cpu, fail_iter = failed_solves(ctrl)
            print(
                f"{robot:7} {backend:9} wall {np.median(wall):6.0f} {np.percentile(wall, 99):6.0f} "
                f"{wall.max():6.0f}  cpu {np.percentile(cpu, 99):6.0f} {cpu.max():6.0f}  it {iterations:3d}  "
                f"failed {ctrl.qp.failures:2d}  relaxed {ctrl.qp.relaxed_total:3d} | failed solve "
                f"{fail_wall:6.0f} {fail_cpu:6.0f}  it {fail_iter:3d}"
            )


if __name__ == "__main__":
    main()
