"""Hostile input at the robot's doors, property-based (hypothesis, derandomized: the same inputs every
run). The long version is scripts/fuzz_long.py."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from taskqp import protocol as p
from tests.sim import hostile
from tests.sim.rawclient import JOINTS, LAYOUT, RawClient

CI = settings(derandomize=True, database=None, deadline=None, suppress_health_check=list(HealthCheck))
DT = 0.012
LINKS = ["Head", "LForeArm", "torso"]
Q = np.zeros(LAYOUT.n)


def _window(clock_window: int) -> p.AcceptanceWindow:
    window = p.AcceptanceWindow(LAYOUT, clock_window)
    for k in range(10):
        window.published(k, k * DT, 1000 + k)
    return window


@settings(CI, max_examples=600)
@given(data=st.data(), clock_window=st.sampled_from([1, p.COMMAND_WINDOW]))
def test_any_command_bytes_are_refused_by_reason_or_accepted_only_when_exact(
    data: st.DataObject, clock_window: int
) -> None:
    window = _window(clock_window)
    seq = data.draw(st.sampled_from([9, 8, 7, 5]))
    payload = data.draw(hostile.command(LAYOUT, seq, seq * DT, Q))
    hostile.check_admission(window, payload, (9, 9 * DT))
    hostile.check_admission(window, payload, (9, 9 * DT))  # the same bytes again: at most one accepted
    assert window.counters.refused >= 1


@settings(CI, max_examples=400)
@given(data=st.data())
def test_any_touch_bytes_are_refused_or_within_the_documented_bounds(data: st.DataObject) -> None:
    window = _window(p.COMMAND_WINDOW)
    payload = data.draw(hostile.touch(9, 9 * DT, LINKS))
    result = window.admit_touch(payload, LINKS)
    c = window.counters
    if isinstance(result, p.ProtocolError):
        assert (c.touches, c.touches_refused) == (0, 1)
        return
    assert (c.touches, c.touches_refused) == (1, 0) and result.link in LINKS
    values = [*result.point, *result.force, result.duration, result.ramp]
    assert all(math.isfinite(v) for v in values)
    assert 0 < result.duration <= p.TOUCH_MAX_DURATION and 0 <= 2 * result.ramp <= result.duration
    assert np.linalg.norm(result.force) <= p.TOUCH_MAX_FORCE
    head = p.decode_header(payload)
    assert 9 - p.TOUCH_WINDOW < head.seq <= 9 and hostile.same_bits(head.stamp, head.seq * DT)


def _once_counted(client: RawClient, sent: dict[str, int], timeout: float = 10.0) -> p.StateMsg:
    """The newest state once the robot has counted as many commands and touches as were sent, or at
    ``timeout`` s: the last ones may still be in flight when the attack ends (a loaded machine delays
    them by cycles). Counted, not refused: an accepted one still fails the test."""
    deadline = time.monotonic() + timeout
    state = client.latest(after=client.last.seq + 3)
    while time.monotonic() < deadline:
        c = state.counters
        if c.refused >= sent["commands"] and c.touches + c.touches_refused >= sent["touches"]:
            break
        state = client.latest(after=state.seq)
    return state


def test_a_live_robot_survives_hostile_commands_and_touches_and_obeys_only_its_controller(
    spawn_robot: Callable[..., Any],
) -> None:
    """A realtime robot process driven by a valid controller while a second session sends hostile
    commands (built on the newest state, asking for HeadYaw = 1.5 rad) and touches: every hostile
    message is refused and counted, the robot stays alive and never moves toward the hostile posture."""
    proc = spawn_robot("--realtime")
    ours = RawClient(proc.endpoint)
    rogue = RawClient(proc.endpoint, token=False)
    touches = rogue.touch_publisher()
    yaw = JOINTS.index("HeadYaw")
    q0 = ours.last.q.copy()
    poison = q0.copy()
    poison[yaw] = 1.5
    sent = {"commands": 0, "touches": 0}
    states: list[p.StateMsg] = []

    @settings(CI, max_examples=400)
    @given(data=st.data())
    def attack(data: st.DataObject) -> None:
        state = ours.latest(after=ours.last.seq)
        states.append(state)
        ours.answer(state, q0)
        # Only what the rule refuses: a well-formed answer from a second session would be obeyed (that
        # is what access control is for, see docs/security.md).
        mirror = p.AcceptanceWindow(LAYOUT, p.COMMAND_WINDOW)
        mirror.published(state.seq, state.stamp, 0)
        payload = data.draw(hostile.command(LAYOUT, state.seq, state.stamp, poison))
        if mirror.admit(payload).command is None:
            rogue.put(payload)
            sent["commands"] += 1
        payload = data.draw(hostile.touch(state.seq, state.stamp, rogue.info.links))
        if isinstance(mirror.admit_touch(payload, rogue.info.links), p.ProtocolError):
            touches.put(payload)
            sent["touches"] += 1

    try:
        attack()
        final = _once_counted(ours, sent)
    finally:
        rogue.close()
        ours.close()
    assert proc.popen.poll() is None, proc.output()
    print(f"hostile inputs sent to the live robot: {sent}")
    c = final.counters
    assert sent["commands"] > 300 and sent["touches"] > 300, sent
    assert c.refused >= sent["commands"] and (c.touches, c.touches_refused) == (0, sent["touches"]), c
    assert all(abs(s.q[yaw] - q0[yaw]) < 3 * np.pi / 180 for s in [*states, final])  # hostile: 86°
    assert len({s.last_applied_seq for s in states}) > len(states) // 2  # our commands kept landing
