"""Long hostile-input run against a live realtime robot process (CI runs a short one: tests/sim/test_fuzz.py).

For --minutes, in batches of hypothesis examples: every generated command and touch is checked against
the acceptance rule in process (tests/sim/hostile.py's property), and each one that rule refuses is
also put on Zenoh, from a second session, to a robot process that a valid controller drives at the
same time. At the end: the robot must be alive, have refused every hostile message, and never have
moved toward the hostile posture. Prints the counts.

    .venv/bin/python scripts/fuzz_long.py --minutes 10
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import zenoh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests package

from taskqp import protocol as p
from taskqp.zenoh_config import free_loopback_port
from tests.sim import hostile
from tests.sim.rawclient import JOINTS, LAYOUT, RawClient


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--batch", type=int, default=500, help="hypothesis examples per batch")
    args = parser.parse_args()
    port = free_loopback_port()
    robot = subprocess.Popen(
        [sys.executable, "-m", "taskqp.sim.process", "pepper", "--realtime", "--port", str(port)],
        stderr=subprocess.DEVNULL,
    )
    counts = {"checked in process": 0, "commands sent": 0, "touches sent": 0, "batches": 0}
    try:
        endpoint = f"tcp/127.0.0.1:{port}"
        ours, rogue = RawClient(endpoint), RawClient(endpoint, token=False)
        touches = rogue.session.declare_publisher(
            p.Keys("pepper").touch, congestion_control=zenoh.CongestionControl.BLOCK
        )
        yaw = JOINTS.index("HeadYaw")
        q0 = ours.last.q.copy()
        poison = q0.copy()
        poison[yaw] = 1.5
        worst_yaw = 0.0

        @settings(
            max_examples=args.batch, database=None, deadline=None, suppress_health_check=list(HealthCheck)
        )
        @given(data=st.data())
        def batch(data: st.DataObject) -> None:
            nonlocal worst_yaw
            state = ours.latest()
            worst_yaw = max(worst_yaw, abs(state.q[yaw] - q0[yaw]))
            if state.seq > ours_answered[0]:
                ours.answer(state, q0)
                ours_answered[0] = state.seq
            window = p.AcceptanceWindow(LAYOUT, p.COMMAND_WINDOW)
            window.published(state.seq, state.stamp, 0)
            payload = data.draw(hostile.command(LAYOUT, state.seq, state.stamp, poison))
            accepted = hostile.check_admission(window, payload, (state.seq, state.stamp))
            counts["checked in process"] += 1
            if not accepted:
                rogue.put(payload)
                counts["commands sent"] += 1
            touch = data.draw(hostile.touch(state.seq, state.stamp, rogue.info.links))
            counts["checked in process"] += 1
            if isinstance(window.admit_touch(touch, rogue.info.links), p.ProtocolError):
                touches.put(touch)
                counts["touches sent"] += 1

        ours_answered = [-1]
        deadline = time.monotonic() + args.minutes * 60
        while time.monotonic() < deadline:
            batch()
            counts["batches"] += 1
            print(f"{counts}", flush=True)
        final = ours.latest(after=ours.last.seq + 3)
        alive = robot.poll() is None
        c = final.counters
        print(f"robot alive: {alive}; refused {c.refused} {dict((k, v) for k, v in c.reasons.items() if v)}")
        print(f"touches accepted {c.touches}, refused {c.touches_refused}; HeadYaw moved {worst_yaw:.4f} rad")
        ok = alive and c.refused >= counts["commands sent"] and c.touches == 0 and worst_yaw < np.radians(3)
        ok = ok and c.touches_refused == counts["touches sent"]
        print("OK" if ok else "FAILED")
        for client in (rogue, ours):
            with contextlib.suppress(zenoh.ZError):  # a loaded machine may time the close out
                client.close()
        return 0 if ok else 1
    finally:
        robot.terminate()
        robot.wait(10)


if __name__ == "__main__":
    sys.exit(main())
