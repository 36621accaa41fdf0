"""The robot link's speed: lockstep throughput, state → command round trip, realtime cycle jitter.

Starts ``python -m taskqp.sim.process pepper`` on a free loopback port and drives it with the
controller's ZenohInterface (answering every state with a constant posture, so the figures are the
link's and the simulator's, not a QP's). Goals: ≥ 1,700 lockstep cycles/s, round trip p99 ≤ 1 ms.

    .venv/bin/python benchmarks/zenoh_roundtrip.py [--cycles 3000] [--realtime-seconds 5] [--lowlatency]

``--lowlatency`` runs both ends with etc/zenoh/lowlatency/*.json5 (Zenoh's low-latency transport).
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import taskqp
from taskqp.interfaces.base import Command
from taskqp.interfaces.zenoh import ZenohInterface
from taskqp.robot.model import load_robot


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


ETC = Path(taskqp.__file__).resolve().parents[2] / "etc" / "zenoh"


def _drive(clock: str, cycles: int, lowlatency: bool) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(cycles/s, round trips µs, one-way state latencies µs, robot send times ns) over ``cycles``."""
    port = _free_port()
    files = {role: str(ETC / "lowlatency" / f"{role}.json5") for role in ("robot", "controller")}
    robot_args = ["--zenoh-config", files["robot"]] if lowlatency else []
    robot = subprocess.Popen(
        [sys.executable, "-m", "taskqp.sim.process", "pepper", f"--{clock}", f"--port={port}", *robot_args],
        stderr=subprocess.DEVNULL,
    )
    joints = load_robot("pepper").joint_names
    config = ZenohInterface.Config(
        type="zenoh",
        robot="pepper",
        endpoint=f"tcp/127.0.0.1:{port}",
        zenoh_config=files["controller"] if lowlatency else None,
    )
    interface = ZenohInterface(config, joints, 0.012, None)
    try:
        sensors = interface.start(np.zeros(len(joints)))
        zeros = np.zeros(len(joints))
        q = sensors.q.copy()
        warmup = 100
        rtt, latency, sent = [], [], []
        for k in range(warmup + cycles):
            if k == warmup:
                start = time.perf_counter()
            interface.write(Command(q, zeros, zeros, sensors.seq))
            sensors = interface.read()
            if k >= warmup:
                rtt.append(sensors.extra["round_trip_ns"] / 1e3)
                latency.append(sensors.extra["latency_ns"] / 1e3)
                sent.append(sensors.extra["send_ns"])
        rate = cycles / (time.perf_counter() - start)
    finally:
        interface.stop()
        robot.terminate()
        robot.wait(10)
    return rate, np.array(rtt), np.array(latency), np.array(sent)


def _physics_step_us(n: int = 500) -> np.ndarray:
    """µs per SimRobot.step (12 physics steps), in this process: the floor under a lockstep cycle."""
    from taskqp.robot.module import load_robot_module
    from taskqp.sim.cli import default_sim_config
    from taskqp.sim.config import SimConfig
    from taskqp.sim.robot import SimRobot

    robot = SimRobot(load_robot_module("pepper"), SimConfig.load(default_sim_config("pepper")))
    q = robot.encoders()
    times = []
    for _ in range(n):
        start = time.perf_counter_ns()
        robot.step(q)
        times.append((time.perf_counter_ns() - start) / 1e3)
    return np.array(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000, help="lockstep cycles (default 3000)")
    parser.add_argument("--realtime-seconds", type=float, default=5.0, help="s of realtime run (default 5)")
    parser.add_argument("--lowlatency", action="store_true", help="Zenoh low-latency transport, both ends")
    args = parser.parse_args()

    step = _physics_step_us()
    rate, rtt, latency, _ = _drive("lockstep", args.cycles, args.lowlatency)
    rtt = rtt[rtt >= 0]
    n_rt = round(args.realtime_seconds / 0.012)
    _, rt_rtt, _, sent = _drive("realtime", n_rt, args.lowlatency)
    jitter = np.abs(np.diff(sent) / 1e6 - 12.0) * 1e3  # µs
    rt_rtt = rt_rtt[rt_rtt >= 0]

    def row(name: str, values: np.ndarray, unit: str = "µs") -> str:
        return f"{name:38s} {np.median(values):9.1f} {np.percentile(values, 99):9.1f}  {unit}"

    print(f"{'':38s} {'median':>9s} {'p99':>9s}" + ("  (lowlatency transport)" if args.lowlatency else ""))
    print(row("SimRobot.step alone (bounds lockstep)", step))
    print(f"{'lockstep throughput (' + str(args.cycles) + ' cycles)':38s} {rate:9.0f} {'':9s}  cycles/s")
    print(row("lockstep state → command round trip", rtt))
    print(row("lockstep state one-way latency", latency))
    print(row(f"realtime round trip ({n_rt} cycles)", rt_rtt))
    print(row("realtime |period − 12 ms|", jitter))
    return 0


if __name__ == "__main__":
    sys.exit(main())
