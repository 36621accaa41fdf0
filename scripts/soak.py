"""Soak: a realtime robot process driven by `taskqp run` (random free motion) for --minutes.

Measured from the robot's own states (a passive Zenoh subscriber) and /proc:

* missed cycles (ticks the robot skipped, its `missed_cycles` counter) and late cycles (states sent
  more than --late-ms after their tick t0 + i·control_dt);
* the drift of the cycle clock: slope of the schedule's phase (the lower envelope of send time − tick,
  `taskqp.bench.schedule`) over the run, µs per minute;
* resident memory of both processes, after a warm-up minute (or a tenth of the run) and at the end;
* refused commands and watchdog holds (both 0 in a healthy run).

    .venv/bin/python scripts/soak.py --minutes 60 [--rt-priority 50]
Exit code 1 if RSS grew by 10 MB or more, the clock drifted (--max-drift µs/min or more), or a command was
refused for another reason than being stale (an answer that came more than 3 cycles late: load).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from taskqp import protocol as p
from taskqp.bench.link import resident_mib
from taskqp.bench.schedule import lateness_s, phase_drift_us_per_min
from taskqp.robot.model import load_robot
from taskqp.zenoh_config import free_loopback_port, open_session

CONTROLLER = """\
robot: pepper
timestep: 0.012
integration: open_loop
# timeout: a machine loaded by other jobs stalled the link for 2 s once; the soak counts such stalls
# (missed and late cycles) rather than stop at the first
interface: {{type: zenoh, endpoint: "tcp/127.0.0.1:{port}", timeout: 30.0, connect_timeout: 60}}
tasks:
  - type: posture
    stiffness: 20.0
constraints:
  - type: joint_limits
plugins:
  - type: random_posture
    joints: [LShoulderPitch, LShoulderRoll, LElbowYaw, LElbowRoll]
    hold: [0.5, 2.0]
    margin: 0.05
    seed: 1
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--late-ms", type=float, default=2.0, help="a state later than this after its tick")
    parser.add_argument(
        "--max-drift", type=float, default=100.0, help="µs/min of clock drift that fail the run (default 100)"
    )
    parser.add_argument(
        "--rt-priority",
        type=int,
        default=0,
        help="run both processes under SCHED_FIFO at this priority (1–99; needs CAP_SYS_NICE), as a "
        "deployment would; 0 (default): the normal scheduler",
    )
    parser.add_argument("--samples", type=Path, help="save the measured states' seq, send_ns, missed (.npz)")
    args = parser.parse_args()
    port = free_loopback_port()
    taskqp = str(Path(sys.executable).with_name("taskqp"))
    realtime = ["chrt", "--fifo", str(args.rt_priority)] if args.rt_priority else []
    robot = subprocess.Popen(
        [*realtime, sys.executable, "-m", "taskqp.sim.process", "pepper", "--realtime", "--port", str(port)],
        stderr=subprocess.DEVNULL,
    )
    layout = p.JointLayout(load_robot("pepper").joint_names)
    samples: list[tuple[int, int, int]] = []  # (seq, send ns, missed cycles so far)
    last: list[p.StateMsg] = []
    lock = threading.Lock()

    def on_state(sample: zenoh.Sample) -> None:
        msg = p.decode_state(layout, sample.payload.to_bytes())
        with lock:
            samples.append((msg.seq, msg.send_ns, msg.counters.missed_cycles))
            last[:] = [msg]

    session = open_session("controller", endpoint=f"tcp/127.0.0.1:{port}")
    session.declare_subscriber(p.Keys("pepper").state, on_state)
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "soak.yaml"
        config.write_text(CONTROLLER.format(port=port))
        controller = subprocess.Popen(
            [*realtime, taskqp, "run", str(config)], stderr=subprocess.PIPE, text=True
        )
        try:
            total = args.minutes * 60
            warmup = min(60.0, total / 10)
            deadline = time.monotonic() + 300
            while not (last and last[0].last_applied_seq > 100) and time.monotonic() < deadline:
                time.sleep(0.1)  # both processes up and stepping: their memory is loaded
            time.sleep(warmup)
            pids = {"robot": robot.pid, "controller": controller.pid}
            rss0 = {name: resident_mib(pid) for name, pid in pids.items()}
            with lock:
                first = len(samples)
            end = time.monotonic() + total - warmup
            while time.monotonic() < end:
                time.sleep(min(30.0, max(end - time.monotonic(), 0.0)))
                if robot.poll() is not None or controller.poll() is not None:
                    break
                with lock:
                    s = last[0]
                print(
                    f"seq {s.seq}: missed {s.counters.missed_cycles}, refused {s.counters.refused}",
                    flush=True,
                )
            early = robot.poll() is not None or controller.poll() is not None
            with lock:
                final = last[0]  # the counters before the controller is stopped (which the robot holds for)
            rss1 = {} if early else {name: resident_mib(pid) for name, pid in pids.items()}
        finally:
            controller.terminate()
            _, err = controller.communicate(timeout=30)
            robot.terminate()
            robot.wait(30)
            session.close()
    if early:
        codes = f"robot {robot.returncode}, controller {controller.returncode}"
        print(f"a process ended early ({codes}): {err.strip()}")
        return 1
    with lock:
        seq, send, missed = (np.array(column, dtype=float) for column in zip(*samples[first:], strict=True))
    if args.samples:
        np.savez(args.samples, seq=seq, send_ns=send, missed=missed)
    lateness = lateness_s(seq, missed, send, dt=0.012)
    lateness -= np.percentile(lateness, 1)  # the schedule's phase: the earliest states are on time
    minutes = (send - send[0]) * 1e-9 / 60
    drift = phase_drift_us_per_min(minutes, lateness)
    late = int(np.count_nonzero(lateness > args.late_ms * 1e-3))
    growth = {k: rss1[k] - rss0[k] for k in rss0}
    c = final.counters
    print(f"ran {minutes[-1] + warmup / 60:.1f} min, {len(seq)} states measured after {warmup:.0f} s warm-up")
    print(
        f"missed cycles {c.missed_cycles}; late (> {args.late_ms} ms) {late} ({100 * late / len(seq):.3f} %)"
    )
    ms = lateness * 1e3
    print(
        f"lateness median {np.median(ms):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms, "
        f"max {ms.max():.1f} ms; clock drift {drift:+.2f} µs/min"
    )
    print(f"RSS MB at warm-up {rss0}, at end {rss1}, growth {growth}")
    reasons = {k: v for k, v in c.reasons.items() if v}
    print(f"refused {c.refused} {reasons}, clamped {c.clamped}, watchdog holds {c.watchdog_holds}")
    print(f"controller: {err.strip()[-200:]}")
    ok = (
        all(g < 10 for g in growth.values())
        and abs(drift) < args.max_drift
        and c.refused == c.reasons["stale"]
    )
    print("OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
