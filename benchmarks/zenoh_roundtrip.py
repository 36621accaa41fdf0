"""The robot link's speed: lockstep throughput, state → command round trip, realtime cycle jitter.

Starts ``python -m taskqp.sim.process pepper`` on a free loopback port and drives it with the
controller's ZenohInterface (answering every state with a constant posture, so the figures are the
link's and the simulator's, not a QP's). Goals: ≥ 1,700 lockstep cycles/s, round trip p99 ≤ 1 ms.

    .venv/bin/python benchmarks/zenoh_roundtrip.py [--cycles 3000] [--realtime-seconds 5]
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import time

import numpy as np

from taskqp.interfaces.base import Command
from taskqp.interfaces.zenoh import ZenohInterface
from taskqp.robot.module import load_robot_module


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _drive(clock: str, cycles: int) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(cycles/s, round trips µs, one-way state latencies µs, robot send times ns) over ``cycles``."""
    port = _free_port()
    robot = subprocess.Popen(
        [sys.executable, "-m", "taskqp.sim.process", "pepper", f"--{clock}", "--port", str(port)],
        stderr=subprocess.DEVNULL,
    )
    joints = list(load_robot_module("pepper").joints)
    config = ZenohInterface.Config(type="zenoh", robot="pepper", endpoint=f"tcp/127.0.0.1:{port}")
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000, help="lockstep cycles (default 3000)")
    parser.add_argument("--realtime-seconds", type=float, default=5.0, help="s of realtime run (default 5)")
    args = parser.parse_args()

    rate, rtt, latency, _ = _drive("lockstep", args.cycles)
    rtt = rtt[rtt >= 0]
    n_rt = round(args.realtime_seconds / 0.012)
    _, rt_rtt, _, sent = _drive("realtime", n_rt)
    jitter = np.abs(np.diff(sent) / 1e6 - 12.0) * 1e3  # µs
    rt_rtt = rt_rtt[rt_rtt >= 0]

    def row(name: str, values: np.ndarray, unit: str = "µs") -> str:
        return f"{name:38s} {np.median(values):9.1f} {np.percentile(values, 99):9.1f}  {unit}"

    print(f"{'':38s} {'median':>9s} {'p99':>9s}")
    print(f"{'lockstep throughput (' + str(args.cycles) + ' cycles)':38s} {rate:9.0f} {'':9s}  cycles/s")
    print(row("lockstep state → command round trip", rtt))
    print(row("lockstep state one-way latency", latency))
    print(row(f"realtime round trip ({n_rt} cycles)", rt_rtt))
    print(row("realtime |period − 12 ms|", jitter))
    return 0


if __name__ == "__main__":
    sys.exit(main())
