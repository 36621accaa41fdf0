"""The controller against the simulated robot over Zenoh: round trip, lockstep speed, resident memory.

Each measurement runs in a process of its own (``python -m taskqp.bench.link CLOCK CYCLES
[--lowlatency]``, which :func:`measure_link` starts), so that the controller's resident memory is a
controller's and not the benchmark's. The child starts the MuJoCo robot process (``taskqp.sim.process
pepper``, lockstep or realtime clock) on a free loopback port, runs the ``pepper_full`` case's
controller over the Zenoh interface for CYCLES cycles and prints one JSON line. ``--lowlatency`` runs
both ends with etc/zenoh/lowlatency/*.json5 (Zenoh's low-latency transport).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from taskqp.bench.cases import all_cases, case_module, controller_config, hand_target
from taskqp.controller import Controller
from taskqp.experiment.child import stop_robot_process
from taskqp.robot.model import RobotModel
from taskqp.sim.cli import etc_dir
from taskqp.zenoh_config import free_loopback_port

WARMUP = 50  # cycles before timing: connection, first solves


def resident_mib(pid: int | str = "self") -> float:
    """VmRSS of a process (MiB), from /proc."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def cpu_seconds(pid: int) -> float:
    """User + system CPU time a process has used (s), from /proc (clock-tick resolution)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _stats(values: list[float], name: str) -> dict[str, float | None]:
    a = np.array([x for x in values if x >= 0])
    if not a.size:
        return {f"{name}_median_us": None, f"{name}_p99_us": None}
    return {f"{name}_median_us": float(np.median(a)), f"{name}_p99_us": float(np.percentile(a, 99))}


def physics_step_us(cycles: int) -> dict[str, float]:
    """``SimRobot.step`` alone (12 physics steps of Pepper), in this process: what bounds lockstep."""
    from taskqp.robot.module import load_robot_module
    from taskqp.sim.cli import default_sim_config
    from taskqp.sim.config import SimConfig
    from taskqp.sim.robot import SimRobot

    robot = SimRobot(load_robot_module("pepper"), SimConfig.load(default_sim_config("pepper")))
    q = robot.encoders()
    times = np.zeros(cycles)
    for k in range(cycles):
        t0 = time.perf_counter_ns()
        robot.step(q)
        times[k] = (time.perf_counter_ns() - t0) * 1e-3
    return {"sim_step_median_us": float(np.median(times)), "sim_step_p99_us": float(np.percentile(times, 99))}


def _run(clock: str, cycles: int, lowlatency: bool) -> dict[str, Any]:
    case = next(c for c in all_cases() if c.name == "pepper_full")
    port = free_loopback_port()
    files = {
        role: str(etc_dir() / "zenoh" / "lowlatency" / f"{role}.json5") for role in ("robot", "controller")
    }
    robot_args = ["--zenoh-config", files["robot"]] if lowlatency else []
    robot = subprocess.Popen(
        [sys.executable, "-m", "taskqp.sim.process", "pepper", f"--{clock}", f"--port={port}", *robot_args],
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        config, _ = controller_config(case, None)
        interface = {"type": "zenoh", "endpoint": f"tcp/127.0.0.1:{port}"}
        if lowlatency:
            interface["zenoh_config"] = files["controller"]
        ctrl = Controller(
            config.model_copy(update={"interface": interface}), robot=RobotModel(case_module(case))
        )
        ctrl.start()
        hand = ctrl.tasks["hand"]
        start = ctrl.state.frame_placement(ctrl.robot.frame_id(case.frame)).copy()
        trips, latencies, sent = [], [], []
        for k in range(WARMUP + cycles):
            if k == WARMUP:
                t0, cpu0, robot_cpu0 = time.perf_counter(), time.process_time(), cpu_seconds(robot.pid)
            hand.set_target(hand_target(case, start, k * case.timestep))  # type: ignore[attr-defined]
            ctrl.step()
            if k >= WARMUP and ctrl.sensors is not None:
                extra = ctrl.sensors.extra
                trips.append(extra.get("round_trip_ns", -1) / 1e3)
                latencies.append(extra.get("latency_ns", -1) / 1e3)
                sent.append(extra.get("send_ns", 0))
        wall = time.perf_counter() - t0
        cpu, robot_cpu = time.process_time() - cpu0, cpu_seconds(robot.pid) - robot_cpu0
        result: dict[str, Any] = {
            "clock": clock,
            "lowlatency": lowlatency,
            "cycles": cycles,
            "cycles_per_s": cycles / wall,
            "realtime_factor": cycles * case.timestep / wall,
            **_stats(trips, "round_trip"),
            **_stats(latencies, "one_way"),
            # CPU per cycle, all threads: what the two processes ask of a shared machine's cores
            "controller_cpu_us": cpu / cycles * 1e6,
            "robot_cpu_us": robot_cpu / cycles * 1e6,
            "controller_rss_mib": resident_mib(),
            "robot_rss_mib": resident_mib(robot.pid),
            "solver_failures": ctrl.solver_failures,
        }
        if clock == "realtime":  # |period − 12 ms| of the robot's sends
            jitter = np.abs(np.diff(np.array(sent, dtype=float)) / 1e6 - case.timestep * 1e3) * 1e3
            result.update(_stats(list(jitter), "period_error"))
        ctrl.stop()
    finally:
        stop_robot_process(robot)
    return result


def measure_link(cycles: int) -> dict[str, Any]:
    """Lockstep (default and low-latency transport) and realtime, each in a child process."""
    out: dict[str, Any] = {}
    for label, args in (
        ("lockstep", ["lockstep", str(cycles)]),
        ("lockstep_lowlatency", ["lockstep", str(cycles), "--lowlatency"]),
        ("realtime", ["realtime", str(min(cycles, 500))]),
    ):
        done = subprocess.run(
            [sys.executable, "-m", "taskqp.bench.link", *args], capture_output=True, text=True, timeout=900
        )
        if done.returncode != 0:
            tail = done.stderr.strip().splitlines()[-1:] or ["no output"]
            out[label] = {"error": f"exited {done.returncode}: {tail[0]}"}
        else:
            out[label] = json.loads(done.stdout.strip().splitlines()[-1])
    out.update(physics_step_us(min(cycles, 1000)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("clock", choices=("lockstep", "realtime"))
    parser.add_argument("cycles", type=int)
    parser.add_argument("--lowlatency", action="store_true")
    args = parser.parse_args()
    print(json.dumps(_run(args.clock, args.cycles, args.lowlatency)))


if __name__ == "__main__":
    main()
