"""Fault injection over real Zenoh on loopback: processes killed, messages dropped, delayed,
duplicated and reordered between the two ends."""

from __future__ import annotations

import itertools
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh

from taskqp import protocol as p
from taskqp.errors import InterfaceError
from taskqp.interfaces.base import Command, Sensors
from taskqp.interfaces.zenoh import ZenohInterface
from taskqp.robot.model import load_robot
from taskqp.zenoh_config import free_loopback_port, open_session
from tests.sim.rawclient import JOINTS, KEYS, LAYOUT
from tests.sim.relay import FaultyRelay

Spawn = Callable[..., Any]
Connect = Callable[..., tuple[ZenohInterface, Sensors]]
TASKQP = str(Path(sys.executable).with_name("taskqp"))

CONTROLLER_YAML = """\
robot: pepper
timestep: 0.012
interface: {{type: zenoh, endpoint: "tcp/127.0.0.1:{port}", timeout: 2.0, connect_timeout: 60{extra}}}
tasks:
  - type: posture
    target: {{HeadYaw: 3.0}}  # rad, beyond the limit (2.09): the constraint stops it there
    stiffness: 20
constraints:
  - type: joint_limits
"""


def _lines(stream: Any, into: list[tuple[float, str]]) -> threading.Thread:
    """Collect (arrival time, line) from a pipe in a thread."""

    def pump() -> None:
        for line in stream:
            into.append((time.monotonic(), line.rstrip("\n")))

    thread = threading.Thread(target=pump, daemon=True)
    thread.start()
    return thread


def _collect(into: list[p.StateMsg]) -> Callable[[zenoh.Sample], None]:
    return lambda sample: into.append(p.decode_state(LAYOUT, sample.payload.to_bytes()))


def _wait_for(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def test_robot_killed_the_controller_says_so_waits_and_resumes(spawn_robot: Spawn, tmp_path: Path) -> None:
    """`on_robot_lost: wait`: the robot process killed mid-run, the controller stops sending, says so
    on one line within 1 s, and drives the robot process started again on the same port."""
    port = free_loopback_port()
    first = spawn_robot(port=port)
    config = tmp_path / "wait.yaml"
    config.write_text(CONTROLLER_YAML.format(port=port, extra=", on_robot_lost: wait"))
    run = subprocess.Popen([TASKQP, "run", str(config)], stderr=subprocess.PIPE, text=True)
    err: list[tuple[float, str]] = []
    _lines(run.stderr, err)
    try:
        _wait_for(lambda: "controller connected" in first.output(), 180, "the controller")
        time.sleep(1.0)  # stepping
        first.popen.kill()
        killed = time.monotonic()
        first.popen.wait(10)
        _wait_for(lambda: any("waiting for it" in line for _, line in err), 10, "the controller's line")
        said_at, line = next((t, line) for t, line in err if "waiting for it" in line)
        assert said_at - killed < 1.0, f"{said_at - killed:.2f} s: {line}"
        assert line.startswith("taskqp: robot process on taskqp/pepper left") and len(err) == 1, err
        second = spawn_robot("--max-cycles", "50", port=port)
        assert second.popen.wait(180) == 0  # the controller answered its 50 cycles
        out = second.output()
        assert "stopped after 50 cycles" in out and "refused 0" in out, out
        assert run.poll() is None  # and waits again
    finally:
        run.send_signal(signal.SIGINT)
        run.wait(30)
    assert any("is back at cycle 0" in line for _, line in err), err
    assert "Traceback" not in "\n".join(line for _, line in err)


def test_controller_killed_the_robot_holds_within_3_cycles_inside_its_limits(
    spawn_robot: Spawn, tmp_path: Path
) -> None:
    robot = spawn_robot("--realtime")
    model = load_robot("pepper")
    yaw = JOINTS.index("HeadYaw")
    near_limit = model.limits.upper[yaw] - 0.1  # rad
    config = tmp_path / "kill.yaml"
    config.write_text(CONTROLLER_YAML.format(port=robot.port, extra=""))
    watcher = open_session("controller", endpoint=robot.endpoint)  # listens only: no token, no commands
    states: list[p.StateMsg] = []
    sub = watcher.declare_subscriber(KEYS.state, _collect(states))
    run = subprocess.Popen([TASKQP, "run", str(config)], stderr=subprocess.DEVNULL)
    try:
        # Killed once the head is at its limit: the realtime robot counts cycles from its own start, so a
        # count of commands since then says little of how far a controller that started late drove it.
        _wait_for(lambda: bool(states) and states[-1].q[yaw] > near_limit, 180, "the head at its limit")
        killed_ns = time.monotonic_ns()  # the robot stamps its states on the same clock (send_ns)
        run.kill()
        run.wait(10)
        time.sleep(0.5)
    finally:
        sub.undeclare()
        watcher.close()
        if run.poll() is None:
            run.kill()
    # Held within 3 cycles of the kill: counted from the robot's first cycle after it (by the states'
    # send time), not from the last command, which a controller starved by a loaded machine may have
    # sent some cycles before being killed.
    last = states[-1].last_applied_seq
    first_after = next(s for s in states if s.last_applied_seq == last)  # the state after the last command
    first_held = next(s for s in states if s.seq > first_after.seq and s.holding)
    killed = 1 + max(s.seq for s in states if s.send_ns <= killed_ns)  # the first cycle after the kill
    assert first_held.seq - max(killed, first_after.seq) <= 3, (killed, first_after.seq, first_held.seq)
    assert all(s.holding for s in states if s.seq >= first_held.seq)
    q = np.array([s.q for s in states])
    stop = 0.02 + 2e-3  # rad: the hard stops sit 0.02 rad past the limits; encoder noise and counts
    below, above = model.limits.lower - stop - q, q - model.limits.upper - stop
    assert np.all(below <= 0) and np.all(above <= 0), [
        (JOINTS[j], float(max(below[:, j].max(), above[:, j].max()))) for j in range(len(JOINTS))
    ]
    # The hold began with the head at its limit, the case the limits are checked for. (Not the last
    # state: the hold keeps the last command, which a head killed while it overshot sits below.)
    held = np.array([s.seq >= first_held.seq for s in states])
    assert q[held, yaw].max() > near_limit


def test_the_last_state_a_robot_sends_before_leaving_is_read_then_its_leaving(
    spawn_robot: Spawn, connect: Connect
) -> None:
    """A robot process that stops after --max-cycles 3 publishes state 3, then withdraws its token.
    A controller that reads only once the process is gone still gets state 3; the next read says the
    robot left. (It said so at once, losing state 3, when the token's end was seen first: on a loaded
    machine, often; or when a wake-up was queued before state 3, or wake-ups filled the ring after it.)"""
    robot = spawn_robot("--max-cycles", "3")
    interface, sensors = connect(robot)
    zeros = np.zeros(len(sensors.q))
    for _ in range(2):
        interface.write(Command(sensors.q, zeros, zeros, sensors.seq))
        sensors = interface.read()
    interface.write(Command(sensors.q, zeros, zeros, sensors.seq))
    assert robot.popen.wait(60) == 0, robot.output()
    _wait_for(lambda: interface._robot_left, 10, "the robot's token to go")
    time.sleep(65 * interface._tick)  # longer than the ring's 64 entries of wake-ups: none may push 3 out
    assert interface.read().seq == 3
    with pytest.raises(InterfaceError, match="left"):
        interface.read()


def test_dropped_delayed_duplicated_reordered_messages_are_never_acted_on_when_stale(
    spawn_robot: Spawn, connect: Connect
) -> None:
    robot = spawn_robot("--realtime")
    watcher = open_session("controller", endpoint=robot.endpoint)  # the robot's own states, unfaulted
    truth: list[p.StateMsg] = []
    sub = watcher.declare_subscriber(KEYS.state, _collect(truth))
    relay = FaultyRelay(robot.endpoint, rate=0.08)
    try:
        interface, sensors = connect(robot, robot="relayed", endpoint=relay.endpoint)
        seqs = [sensors.seq]
        q0 = sensors.q.copy()
        zeros = np.zeros(len(q0))
        for k in range(400):
            q = q0 + 0.3 * np.sin(2 * np.pi * k * 0.012) * (np.arange(len(q0)) % 3 == 0)
            interface.write(Command(q, zeros, zeros, sensors.seq))
            sensors = interface.read()
            seqs.append(sensors.seq)
        time.sleep(0.1)
    finally:
        relay.close()
        sub.undeclare()
        watcher.close()
    assert all(b > a for a, b in itertools.pairwise(seqs))  # never an older or repeated state
    assert min(relay.faults.values()) > 5, relay.faults
    # Robot side: every command applied answered one of the 3 newest states; stale ones were refused.
    # A command applied at the tick that published state s answers one of s − 3 … s − 1. The watcher may
    # miss states (DROP, on a loaded machine): a change seen between a and b happened at some s in
    # (a, b].
    changes = [(a, b) for a, b in itertools.pairwise(truth) if b.last_applied_seq != a.last_applied_seq]
    assert len(changes) > 200
    for before, state in changes:
        assert before.seq + 1 - p.COMMAND_WINDOW <= state.last_applied_seq < state.seq, (before, state)
    reasons = truth[-1].counters.reasons
    assert reasons["duplicate"] > 0 and reasons["stale"] > 0, reasons
    assert truth[-1].counters.refused == reasons["duplicate"] + reasons["stale"], reasons


def test_a_failed_qp_holds_flagged_and_logged_and_nothing_non_finite_leaves(
    spawn_robot: Spawn, connect: Connect, tmp_path: Path
) -> None:
    """A task that makes every QP non-finite (a target of 1e308 rad: finite, as the config requires,
    but its error times the stiffness overflows): the controller holds, flags and logs each failure,
    and the robot process receives only finite commands (it counts any other as refused)."""
    import pyarrow.parquet as pq

    robot = spawn_robot()
    config = tmp_path / "nan.yaml"
    text = CONTROLLER_YAML.format(port=robot.port, extra="").replace("HeadYaw: 3.0", "HeadYaw: 1.0e308")
    config.write_text(text + "duration: 0.6\n")
    log = tmp_path / "nan.parquet"
    run = subprocess.run(
        [TASKQP, "run", str(config), "--log", str(log)], capture_output=True, text=True, timeout=120
    )
    # Every step failed: more than max_failed_share, so the run says so and exits 1.
    assert run.returncode == 1 and "solver failed on 50 of 50 steps" in run.stdout, (run.stdout, run.stderr)
    table = pq.read_table(log)
    assert np.all(np.asarray(table["solver.ok"]) == 0) and np.asarray(table["solver.failures"])[-1] == 50
    for column in table.column_names:
        if column.startswith(("q_d.", "qdot_d.", "tau_d.")):
            assert np.all(np.isfinite(np.asarray(table[column]))), column
    assert np.all(np.asarray(table["interface.refused"]) == 0)  # the robot's own count: all were finite
    # and the interface itself refuses to put a non-finite value on the wire
    interface, sensors = connect(spawn_robot())
    q = sensors.q.copy()
    q[JOINTS.index("HeadPitch")] = np.inf
    zeros = np.zeros(len(q))
    with pytest.raises(InterfaceError, match=r"non-finite command for state 0: q\[HeadPitch\] = inf"):
        interface.write(Command(q, zeros, zeros, sensors.seq))
