"""The command acceptance rule (docs/protocol.md, "Accepting a command") against a real robot process.

Each test replays a poison case found by an independent client written from the protocol doc: before
the rule, these killed the realtime robot, locked it out, moved a joint from an old command or were
obeyed without being counted.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import zenoh

from taskqp import protocol as p
from tests.sim.rawclient import JOINTS, RawClient, command_bytes

Spawn = Callable[..., Any]
DEG = np.pi / 180
YAW = JOINTS.index("HeadYaw")


@pytest.fixture
def client_for() -> Iterator[Callable[..., RawClient]]:
    clients: list[RawClient] = []

    def make(proc: Any, **kwargs: Any) -> RawClient:
        client = RawClient(proc.endpoint, **kwargs)
        clients.append(client)
        return client

    yield make
    for client in clients:
        client.close()


def _moved(q: np.ndarray, yaw: float) -> np.ndarray:
    out = q.copy()
    out[YAW] = yaw
    return out


def _drive(client: RawClient, q: np.ndarray, cycles: int) -> p.StateMsg:
    """Answer every state with ``q`` for ``cycles`` states."""
    state = client.latest()
    for _ in range(cycles):
        client.answer(state, q)
        state = client.latest(after=state.seq)
    return state


def _refusals(state: p.StateMsg) -> dict[str, int]:
    return {k: v for k, v in state.counters.reasons.items() if v}


@pytest.mark.parametrize("clock", ["--realtime", "--lockstep"])
def test_extreme_and_future_seqs_are_refused_and_the_robot_stays_in_control(
    spawn_robot: Spawn, client_for: Callable[..., RawClient], clock: str
) -> None:
    """seq = 2⁶³ or 2⁶⁴ − 1 killed the realtime process (struct.error in encode_state); seq = k + 1000
    was applied and then locked every valid command out for 1000 cycles; 2⁶³ − 1 until restart."""
    proc = spawn_robot(clock)
    client = client_for(proc)
    q0 = client.last.q.copy()
    state = _drive(client, q0, 5)
    poison = _moved(q0, 1.0)
    for seq in (2**63, 2**64 - 1, 2**63 - 1, state.seq + 1000):
        client.put(command_bytes(seq, state.stamp, poison))
    target = _moved(q0, -0.4)
    state = _drive(client, target, 60)
    assert proc.popen.poll() is None, proc.output()
    late = {"stale"}  # our own answers, when this process lags more than 3 cycles on a loaded machine
    assert {k: v for k, v in _refusals(state).items() if k not in late} == {"future": 4}, _refusals(state)
    assert state.seq - p.COMMAND_WINDOW <= state.last_applied_seq < state.seq  # valid answers applied
    assert abs(state.q[YAW] - (-0.4)) < 2 * DEG, state.q[YAW] / DEG


def test_an_old_command_after_a_pause_is_refused_and_the_hold_stays(
    spawn_robot: Spawn, client_for: Callable[..., RawClient]
) -> None:
    """After a pause in the command stream, a command older than the current state but newer than the
    last applied one was accepted, moved the joint 65° and cleared the watchdog hold."""
    proc = spawn_robot("--realtime")
    client = client_for(proc)
    q0 = client.last.q.copy()
    _drive(client, q0, 5)
    old = client.state(after=client.last.seq)  # answered by nobody
    time.sleep(0.5)  # > the 0.3 s watchdog
    held = client.state(after=old.seq + 30)
    assert held.holding
    client.answer(old, _moved(q0, 1.1))
    time.sleep(0.15)
    later = client.latest(after=held.seq)
    assert later.holding and later.counters.reasons["stale"] == held.counters.reasons["stale"] + 1, later
    assert abs(later.q[YAW] - q0[YAW]) < 0.5 * DEG
    assert later.last_applied_seq < old.seq


def test_a_second_answer_to_a_state_is_refused_as_a_duplicate(
    spawn_robot: Spawn, client_for: Callable[..., RawClient]
) -> None:
    """Two answers to one state: the first accepted is applied, the other refused and counted (two
    controllers on one robot no longer make a joint flap between their targets unnoticed)."""
    proc = spawn_robot("--realtime")
    client = client_for(proc)
    q0 = client.last.q.copy()
    state = client.latest()
    first, second = _moved(q0, 0.5), _moved(q0, -0.5)
    for _ in range(60):
        client.answer(state, first)
        client.answer(state, second)
        state = client.latest(after=state.seq)
    reasons = state.counters.reasons
    assert reasons["duplicate"] >= 1 and state.counters.refused == reasons["duplicate"] + reasons["stale"]
    assert abs(state.q[YAW] - 0.5) < 2 * DEG, state.q[YAW] / DEG  # the second answers were never applied


def test_reserved_fields_and_nan_stamps_are_refused_and_republished_states_count_them(
    spawn_robot: Spawn, client_for: Callable[..., RawClient]
) -> None:
    """Header flags, the reserved field and a NaN stamp were accepted; a lockstep robot's republished
    state carried counters frozen at the time it was first sent."""
    proc = spawn_robot("--lockstep")
    client = client_for(proc)
    s0 = client.last
    poison = _moved(s0.q, 1.0)
    client.put(command_bytes(s0.seq, float("nan"), poison))
    client.put(command_bytes(s0.seq, s0.stamp + 0.012, poison))
    time.sleep(0.3)
    again = client.state(after=s0.seq - 1)  # state 0 again: not answered by those, republished
    while again.counters.refused < 2:
        again = client.state(after=s0.seq - 1)
    assert again.seq == s0.seq and _refusals(again) == {"stamp": 2}
    # Answers to state 0 by their seq and stamp, refused for their header: the robot holds a cycle.
    client.put(command_bytes(s0.seq, s0.stamp, poison, flags=1))
    s1 = client.state(after=s0.seq)
    client.put(command_bytes(s1.seq, s1.stamp, poison, reserved=0xFFFF))
    s2 = client.state(after=s1.seq)
    assert s1.holding and s2.holding and _refusals(s2) == {"stamp": 2, "reserved": 2}
    client.answer(s2, s0.q)
    s3 = client.state(after=s2.seq)
    assert s3.last_applied_seq == s2.seq and not s3.holding
    np.testing.assert_allclose(s3.q, s0.q, atol=0.5 * DEG)


def test_the_watchdog_runs_on_wall_time(spawn_robot: Spawn, client_for: Callable[..., RawClient]) -> None:
    """A starved robot (here: stopped for 0.5 s) holds as soon as it runs again, since more than the
    watchdog's 0.3 s of wall time passed without a command; counting cycles, it held 25 cycles later."""
    proc = spawn_robot("--realtime")
    client = client_for(proc)
    state = _drive(client, client.last.q, 10)
    state = client.latest(after=state.seq + 3)  # our last answer has landed: nothing left in flight
    assert not state.holding and state.last_applied_seq >= 0
    proc.popen.send_signal(signal.SIGSTOP)
    time.sleep(0.5)
    proc.popen.send_signal(signal.SIGCONT)
    missed = state.counters.missed_cycles  # a loaded machine may have skipped some already
    resumed = client.state(after=state.seq)
    while resumed.counters.missed_cycles < missed + 30:  # states sent before the stop
        resumed = client.state(after=resumed.seq)
    assert resumed.holding, resumed  # the first state after the 0.5 s stop, which skipped ~40 ticks
    _drive(client, client.last.q, 3)
    assert not client.last.holding


def test_touches_must_answer_a_state_and_bad_values_never_reach_the_physics(
    spawn_robot: Spawn, client_for: Callable[..., RawClient]
) -> None:
    """A touch whose ramps exceed its duration crashed the robot process (a validation error in the
    loop); now it is refused with the touches of the future or with bad fields, all counted."""
    proc = spawn_robot("--realtime")
    client = client_for(proc)
    touch_pub = client.session.declare_publisher(
        p.Keys("pepper").touch, congestion_control=zenoh.CongestionControl.BLOCK
    )
    state = client.latest()
    good = p.TouchMsg("LForeArm", np.zeros(3), np.array([5.0, 0, 0]), 0.5, 0.1)
    bad_ramp = bytearray(p.encode_touch(good, state.seq, state.stamp))
    bad_ramp[96:104] = np.float64(0.4).tobytes()  # ramp in and out 0.8 s > 0.5 s
    touch_pub.put(bytes(bad_ramp))
    touch_pub.put(p.encode_touch(good, state.seq + 10_000, state.stamp))  # future
    touch_pub.put(p.encode_touch(good, state.seq, float("nan")))  # not that state's stamp
    touch_pub.put(p.encode_touch(p.TouchMsg("Nose", np.zeros(3), np.ones(3), 0.5), state.seq, state.stamp))
    touch_pub.put(p.encode_touch(good, state.seq, state.stamp))
    later = client.latest(after=state.seq + 20)
    assert proc.popen.poll() is None, proc.output()
    assert (later.counters.touches, later.counters.touches_refused) == (1, 4)
