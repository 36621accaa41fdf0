"""The robot process and the controller's Zenoh interface, end to end over loopback.

Every test starts real ``python -m taskqp.sim.process`` subprocesses on free ports (the interface is
started while the process is still importing, so start-up order is exercised each time).
"""

from __future__ import annotations

import itertools
import json
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from taskqp import protocol as p
from taskqp.errors import ConfigError, InterfaceError
from taskqp.interfaces.base import Command, Sensors
from taskqp.interfaces.zenoh import ZenohInterface, query_info
from taskqp.robot.model import load_robot
from taskqp.sim.cli import etc_dir
from taskqp.zenoh_config import Role, load_config, open_session

Spawn = Callable[..., Any]  # conftest.spawn_robot
Connect = Callable[..., tuple[ZenohInterface, Sensors]]  # conftest.connect
JOINTS = load_robot("pepper").joint_names  # the order both ends use
DT = 0.012
DEG = np.pi / 180


def hold(interface: ZenohInterface, sensors: Sensors, q: np.ndarray) -> Sensors:
    """Answer ``sensors`` with ``q`` and return the next state."""
    zeros = np.zeros(len(q))
    interface.write(Command(q, zeros, zeros, sensors.seq))
    return interface.read()


def _ramp(q0: np.ndarray, q1: np.ndarray, k: int, n: int) -> np.ndarray:
    s = 0.5 - 0.5 * np.cos(np.pi * min(k, n) / n)
    return q0 + s * (q1 - q0)


def test_posture_motion_converges(spawn_robot: Spawn, connect: Connect) -> None:
    proc = spawn_robot()
    interface, sensors = connect(proc)
    q0 = sensors.q.copy()
    target = q0.copy()
    moves = {"HeadYaw": 0.6, "HeadPitch": -0.2, "LShoulderPitch": 1.0}
    for name, value in moves.items():
        target[JOINTS.index(name)] = value
    for k in range(150):  # 1 s cosine ramp, then 0.8 s of holding
        sensors = hold(interface, sensors, _ramp(q0, target, k, 83))
    error = np.abs(sensors.q - target)
    for name in ("HeadYaw", "HeadPitch"):
        assert error[JOINTS.index(name)] < 1.5 * DEG, f"{name}: {error[JOINTS.index(name)] / DEG:.2f}°"
    # the shoulder carries the arm: position control leaves a gravity sag of a few degrees
    i = JOINTS.index("LShoulderPitch")
    assert error[i] < 4 * DEG, f"LShoulderPitch: {error[i] / DEG:.2f}°"
    assert sensors.extra["refused"] == 0 and sensors.extra["last_applied_seq"] == sensors.seq - 1


def _run_sequence(interfaces: list[tuple[ZenohInterface, Sensors]], cycles: int) -> list[list[tuple]]:
    """Drive several lockstep robots with the same commands, in turn; their state sequences."""
    q0 = interfaces[0][1].q.copy()
    traces: list[list[tuple]] = [[] for _ in interfaces]
    current = [s for _, s in interfaces]
    for k in range(cycles):
        q = q0 + 0.3 * np.sin(2 * np.pi * k * DT) * (np.arange(len(q0)) % 3 == 0)
        for j, (interface, _) in enumerate(interfaces):
            s = current[j]
            traces[j].append((s.seq, s.stamp, s.q.tobytes()))
            current[j] = hold(interface, s, q)
    return traces


def test_lockstep_runs_with_the_same_seed_are_identical(spawn_robot: Spawn, connect: Connect) -> None:
    procs = [spawn_robot("--seed", "3"), spawn_robot("--seed", "3"), spawn_robot("--seed", "4")]
    same_a, same_b, other = _run_sequence([connect(proc) for proc in procs], 120)
    assert [seq for seq, _, _ in same_a] == list(range(120))
    assert same_a == same_b
    assert same_a != other  # the seed drives the encoder noise


LEFT_ARM = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"]


def _largest_joint_torque(link: str, force: np.ndarray, q_by_name: dict[str, float]) -> tuple[str, float]:
    """The arm joint that a force at the link origin loads most, and the sign of that load (J^T f)."""
    robot = load_robot("pepper")
    model = robot.model
    data = model.createData()
    q = np.array([q_by_name[name] for name in robot.joint_names])
    jacobian = pin.computeFrameJacobian(model, data, q, model.getFrameId(link), pin.LOCAL_WORLD_ALIGNED)
    tau = dict(zip(robot.joint_names, jacobian[:3].T @ force, strict=True))
    joint = max(LEFT_ARM, key=lambda name: abs(tau[name]))
    return joint, float(np.sign(tau[joint]))


def test_scripted_touch_deflects_the_joint_in_the_force_direction(
    spawn_robot: Spawn, connect: Connect, tmp_path: Path
) -> None:
    force = np.array([10.0, 0.0, 0.0])  # N, world: push the hanging left forearm forward
    scenario = tmp_path / "push.yaml"
    scenario.write_text(
        "touches:\n  - {link: LForeArm, point: [0, 0, 0], force: [10, 0, 0], onset: 0.6, "
        "duration: 0.6, ramp: 0.1}\n"
    )
    proc = spawn_robot("--scenario", str(scenario))
    interface, sensors = connect(proc)
    q0 = sensors.q.copy()
    before = during = q0
    for _ in range(100):
        sensors = hold(interface, sensors, q0)
        if sensors.seq == 45:  # 0.54 s, before the onset
            before = sensors.q.copy()
        if sensors.seq == 90:  # 1.08 s, 0.38 s into the full push
            during = sensors.q.copy()
    joint, sign = _largest_joint_torque("LForeArm", force, dict(zip(JOINTS, before, strict=True)))
    i = JOINTS.index(joint)
    assert sign * (during[i] - before[i]) > 1 * DEG, (
        f"{joint} moved {(during[i] - before[i]) / DEG:+.2f}°, expected sign {sign:+.0f}"
    )


def test_refused_and_clamped_commands_are_counted(spawn_robot: Spawn, connect: Connect) -> None:
    proc = spawn_robot()
    interface, s0 = connect(proc)
    layout = p.JointLayout(JOINTS)
    q0 = s0.q.copy()
    zeros = np.zeros(len(JOINTS))

    nan = q0.copy()
    nan[JOINTS.index("HeadYaw")] = np.nan
    with pytest.raises(InterfaceError, match="refusing to send a non-finite command"):
        interface.write(Command(nan, zeros, zeros, s0.seq))  # the controller's end never sends it
    session = open_session("controller", endpoint=proc.endpoint)
    try:
        assert query_info(session, p.Keys("pepper"), 60.0) is not None  # connected: a put would not be lost
        rogue = session.declare_publisher(p.Keys("pepper").command)
        rogue.put(p.encode_command(layout, p.CommandMsg(s0.seq, nan, zeros, zeros, s0.stamp)))
        s1 = interface.read()  # answered, refused: the robot holds for the cycle
        assert (s1.extra["refused"], s1.extra["last_applied_seq"], s1.extra["holding"]) == (1, -1, True)
        # a controller with one joint missing, one speaking another protocol version, one with a wrong stamp
        short = p.JointLayout(JOINTS[:-1])
        rogue.put(p.encode_command(short, p.CommandMsg(s1.seq, q0[:-1], zeros[:-1], zeros[:-1], s1.stamp)))
        s2 = interface.read()  # that one named state 1 with its stamp: it ended the wait, refused
        old = bytearray(p.encode_command(layout, p.CommandMsg(s2.seq, q0 + 0.3, zeros, zeros, s2.stamp)))
        old[4] = 1
        rogue.put(bytes(old))
        rogue.put(p.encode_command(layout, p.CommandMsg(s2.seq, q0 + 0.3, zeros, zeros, s2.stamp + 1)))
        time.sleep(0.3)  # not answers: the robot still waits for one (and republishes state 2)
    finally:
        session.close()
    beyond = q0.copy()
    beyond[JOINTS.index("HeadYaw")] = 10.0  # rad, far past the limit
    s3 = hold(interface, s2, beyond)
    assert s3.seq == s2.seq + 1
    refusals = {k: v for k, v in s3.extra["refusals"].items() if v}
    assert refusals == {"non_finite": 1, "joints": 1, "version": 1, "stamp": 1}, refusals
    assert (s3.extra["refused"], s3.extra["clamped"], s3.extra["last_applied_seq"]) == (4, 1, s2.seq)
    assert not s3.extra["holding"]
    np.testing.assert_allclose(s2.q, q0, atol=0.5 * DEG)  # nothing refused was applied


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["kill", "term"])
def test_stopping_the_robot_process_makes_read_fail_within_the_timeout(
    spawn_robot: Spawn, connect: Connect, sig: int
) -> None:
    proc = spawn_robot()
    interface, sensors = connect(proc, timeout=1.5)
    for _ in range(5):
        sensors = hold(interface, sensors, sensors.q)
    proc.popen.send_signal(sig)
    start = time.monotonic()
    with pytest.raises(InterfaceError, match=r"left|stopped publishing on taskqp/pepper/state for 1\.5 s"):
        for _ in range(1000):
            sensors = hold(interface, sensors, sensors.q)
    assert time.monotonic() - start < 1.5 + 0.5
    code = proc.popen.wait(10)
    if sig == signal.SIGTERM:
        # 5 or 6: the command in flight when the signal lands may still be applied
        assert code == 0 and re.search(r"stopped after [56] cycles", proc.output()), proc.output()


def test_silence_without_a_liveliness_drop_times_out(spawn_robot: Spawn, connect: Connect) -> None:
    proc = spawn_robot()
    interface, sensors = connect(proc, timeout=0.5)
    proc.popen.send_signal(signal.SIGSTOP)  # frozen, not gone: the link and the token stay up
    try:
        start = time.monotonic()
        with pytest.raises(InterfaceError, match=r"stopped publishing on taskqp/pepper/state for 0\.5 s"):
            hold(interface, sensors, sensors.q)
        assert time.monotonic() - start < 0.5 + 0.5
    finally:
        proc.popen.send_signal(signal.SIGCONT)


def test_realtime_clock_and_watchdog(spawn_robot: Spawn, connect: Connect) -> None:
    proc = spawn_robot("--realtime")
    interface, sensors = connect(proc)
    q0 = sensors.q.copy()
    sent = []  # the robot's send times, ns: its cycle, seen from its own clock
    for _ in range(40):
        sensors = hold(interface, sensors, q0)
        sent.append((sensors.seq, sensors.extra["send_ns"]))
    while sensors.extra["holding"]:  # a loaded machine can stall this process for 0.3 s: a hold
        sensors = hold(interface, sensors, q0)
    last = sensors.q.copy()
    periods = [(b - a) / (j - i) * 1e-9 for (i, a), (j, b) in itertools.pairwise(sent) if j > i]
    assert abs(np.median(periods) - DT) < 0.001, f"median period {np.median(periods) * 1e3:.2f} ms"
    silent_from, holds = time.monotonic(), sensors.extra["watchdog_holds"]  # our last command is out
    while not sensors.extra["holding"] or sensors.extra["watchdog_holds"] < holds + 5:
        sensors = interface.read()
        assert time.monotonic() - silent_from < 60, "the watchdog never held"
    assert time.monotonic() - silent_from >= 0.3  # 25 × 12 ms of wall time since that command, not sooner
    np.testing.assert_allclose(sensors.q, last, atol=0.5 * DEG)  # held where it was
    for _ in range(3):
        sensors = hold(interface, sensors, q0)
    assert not sensors.extra["holding"]


def test_live_touch_from_the_cli(spawn_robot: Spawn, connect: Connect) -> None:
    proc = spawn_robot("--realtime")
    interface, sensors = connect(proc)
    states: list[p.StateMsg] = []
    watcher = open_session("controller", endpoint=proc.endpoint)
    layout = p.JointLayout(JOINTS)
    sub = watcher.declare_subscriber(
        p.Keys("pepper").state, lambda s: states.append(p.decode_state(layout, s.payload.to_bytes()))
    )
    for _ in range(30):  # no command: the robot holds its start posture
        sensors = interface.read()
    before = sensors.q.copy()
    taskqp = str(Path(sys.executable).with_name("taskqp"))
    port = ["--port", str(proc.port), "--timeout", "60"]  # s: a loaded machine
    bad = subprocess.run(
        [taskqp, "touch", "Nose", "--force", "0", "0", "1", "--duration", "1", *port],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and bad.stderr.startswith("taskqp: error: unknown link 'Nose'"), bad.stderr
    force = ["--force", "10", "0", "0", "--duration", "1.0"]
    done = subprocess.run(
        [taskqp, "touch", "LForeArm", *force, *port], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0 and "touch taken by taskqp/pepper at cycle" in done.stdout, done.stderr
    try:
        # 25 cycles into the push (it lasts 83): counted from the state that counts it, not from now
        taken = next(s.seq for s in states if s.counters.touches == 1)
        deadline = time.monotonic() + 60
        while states[-1].seq < taken + 25:
            assert time.monotonic() < deadline, "the robot stopped publishing"
            time.sleep(0.01)
    finally:
        sub.undeclare()
        watcher.close()
    pushed = next(s for s in states if s.seq >= taken + 25)
    joint, sign = _largest_joint_torque(
        "LForeArm", np.array([10.0, 0, 0]), dict(zip(JOINTS, before, strict=True))
    )
    i = JOINTS.index(joint)
    assert sign * (pushed.q[i] - before[i]) > 1 * DEG


def test_mismatched_controllers_are_refused_at_start(spawn_robot: Spawn, connect: Connect) -> None:
    proc = spawn_robot()
    reversed_order = r"joint order hash mismatch: robot has \['\w+', .*\], controller expects \['RWristYaw'"
    with pytest.raises(InterfaceError, match=reversed_order):
        connect(proc, joint_names=JOINTS[::-1])
    with pytest.raises(InterfaceError, match=r"control period mismatch: robot 'pepper' runs at 0\.012 s"):
        connect(proc, timestep=0.005)
    with pytest.raises(InterfaceError, match=r"no robot process answered on taskqp/ghost/info within 0\.5 s"):
        connect(proc, robot="ghost", connect_timeout=0.5)


def test_info_reply_describes_the_robot(spawn_robot: Spawn) -> None:
    proc = spawn_robot("--realtime")
    session = open_session("controller", endpoint=proc.endpoint)
    try:
        info = query_info(session, p.Keys("pepper"), 120.0)  # a robot process starting on a loaded machine
        assert info is not None
        assert (info.robot, info.joints, info.control_dt, info.clock) == ("pepper", JOINTS, DT, "realtime")
        assert "LForeArm" in info.links and info.watchdog_cycles == 25
        # truth flows only to those who subscribe
        truths: list[bytes] = []
        sub = session.declare_subscriber(
            p.Keys("pepper").truth, lambda s: truths.append(s.payload.to_bytes())
        )
        deadline = time.monotonic() + 60
        while not truths:  # the first truth once the robot has seen the subscriber
            assert time.monotonic() < deadline, "no truth within 60 s"
            time.sleep(0.01)
        sub.undeclare()
    finally:
        session.close()
    truth = p.decode_truth(p.JointLayout(JOINTS), p.JointLayout(info.links), truths[-1])
    assert truth.q.shape == truth.tau.shape == (len(JOINTS),) and np.abs(truth.tau).max() > 0


CONTROLLER_YAML = """\
robot: pepper
timestep: 0.012
duration: 0.6
interface: {{type: zenoh, endpoint: "{endpoint}", timeout: 2.0, connect_timeout: 60}}
tasks:
  - type: posture
    target: {{HeadYaw: 0.3}}
    stiffness: 10
constraints:
  - type: joint_limits
"""


def test_taskqp_run_drives_the_robot_process(spawn_robot: Spawn, tmp_path: Path) -> None:
    proc = spawn_robot()
    config = tmp_path / "pepper_zenoh.yaml"
    config.write_text(CONTROLLER_YAML.format(endpoint=proc.endpoint))
    taskqp = str(Path(sys.executable).with_name("taskqp"))
    run = subprocess.run([taskqp, "run", str(config)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert "ran 50 steps" in run.stdout
    # the robot answered every step and is waiting for the next command
    assert proc.popen.poll() is None
    assert proc.stop() == 0 and "stopped after 50 cycles" in proc.output(), proc.output()


def test_a_taken_port_is_an_interface_error(spawn_robot: Spawn) -> None:
    proc = spawn_robot()
    deadline = time.monotonic() + 20
    while "robot 'pepper'" not in proc.output() and time.monotonic() < deadline:
        time.sleep(0.05)  # until the process listens
    with pytest.raises(InterfaceError, match=f"cannot open a Zenoh session .*{proc.port}.*in use"):
        open_session("robot", port=proc.port)


@pytest.mark.parametrize("role", ["robot", "controller"])
def test_etc_zenoh_files_spell_out_the_built_in_defaults(role: Role) -> None:
    from_file = load_config(role, etc_dir() / "zenoh" / f"{role}.json5")
    built_in = load_config(role)
    keys = ["mode", "listen/endpoints", "connect/endpoints", "connect/retry", "scouting/multicast/enabled"]
    for key in [*keys, "scouting/gossip/enabled"]:
        assert from_file.get_json(key) == built_in.get_json(key), key


def test_endpoint_and_port_overrides() -> None:
    assert json.loads(load_config("robot", port=9100).get_json("listen/endpoints")) == ["tcp/127.0.0.1:9100"]
    controller = load_config("controller", endpoint="tcp/10.0.0.2:7447#iface=eth0", port=9100)
    assert json.loads(controller.get_json("connect/endpoints")) == ["tcp/10.0.0.2:9100#iface=eth0"]
    client = load_config("robot", etc_dir() / "zenoh" / "two-machines" / "robot-client.json5", port=9100)
    assert json.loads(client.get_json("connect/endpoints")) == ["tcp/192.168.1.20:9100"]
    with pytest.raises(ConfigError, match="file not found"):
        load_config("robot", "/nonexistent.json5")


def test_cli_bad_input_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    from taskqp.cli import main

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    cases = [
        (["sim", "pepper", "--config", "/nonexistent/sim.yaml"], "/nonexistent/sim.yaml: file not found"),
        (["sim", "pepper", "--duration", "-1"], "--duration must be positive"),
        (
            [
                "touch",
                "LForeArm",
                "--force",
                "1",
                "0",
                "0",
                "--duration",
                "1",
                "--port",
                str(port),
                "--timeout",
                "0.3",
            ],
            "no robot process answered on taskqp/pepper/info within 0.3 s",
        ),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err


def test_two_controller_runs_with_the_same_seed_log_the_same(spawn_robot: Spawn, tmp_path: Path) -> None:
    """The whole loop -- controller, Zenoh, simulated robot -- is deterministic in lockstep: two
    `taskqp run` on two robot processes with the same seed write the same log (timings aside)."""
    import pyarrow.parquet as pq

    from tests.conftest import ETC

    taskqp = str(Path(sys.executable).with_name("taskqp"))
    tables = []
    for k in range(2):
        proc = spawn_robot("--seed", "7", "--scenario", str(ETC / "scenarios" / "push_left_forearm.yaml"))
        config = tmp_path / f"run{k}.yaml"
        config.write_text(
            CONTROLLER_YAML.format(endpoint=proc.endpoint).replace("duration: 0.6", "duration: 2.0")
        )
        log = tmp_path / f"run{k}.parquet"
        run = subprocess.run(
            [taskqp, "run", str(config), "--log", str(log)], capture_output=True, text=True, timeout=60
        )
        assert run.returncode == 0, run.stderr
        tables.append(pq.read_table(log))
    wall_clock = ("time.", "interface.latency_us")  # measured durations differ from run to run
    columns = [c for c in tables[0].column_names if not c.startswith(wall_clock)]
    assert len(columns) > 50 and tables[0].num_rows == round(2.0 / 0.012)
    for column in columns:
        assert tables[0][column].equals(tables[1][column]), column
    # and the push really moved the arm off its command (the runs are not trivially equal)
    error = np.asarray(tables[0]["q_d.LShoulderRoll"]) - np.asarray(tables[0]["q.LShoulderRoll"])
    assert np.ptp(error) > np.radians(1.0)


def test_ground_truth_is_logged_when_asked(spawn_robot: Spawn, tmp_path: Path) -> None:
    """`interface: {truth: true}` logs the simulator's truth next to the encoders, cycle by cycle."""
    import pyarrow.parquet as pq

    from tests.conftest import ETC

    proc = spawn_robot("--scenario", str(ETC / "scenarios" / "push_left_forearm.yaml"))
    config = tmp_path / "truth.yaml"
    yaml_text = CONTROLLER_YAML.format(endpoint=proc.endpoint).replace("duration: 0.6", "duration: 3.0")
    config.write_text(yaml_text.replace("connect_timeout: 60}", "connect_timeout: 60, truth: true}"))
    log = tmp_path / "truth.parquet"
    taskqp = str(Path(sys.executable).with_name("taskqp"))
    run = subprocess.run(
        [taskqp, "run", str(config), "--log", str(log)], capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    table = pq.read_table(log)
    t = np.asarray(table["t"])
    force = np.asarray(table["interface.truth.external.LForeArm"])
    assert not np.isnan(force).any()
    np.testing.assert_allclose(force[(t > 1.1) & (t < 2.4)], 10.0, atol=1e-9)  # the scripted 10 N push
    assert np.all(force[(t < 0.95) | (t > 2.6)] == 0.0)
    assert np.all(np.asarray(table["interface.truth.external.RForeArm"]) == 0.0)
    # The encoders are the true angles, quantized to 2π/4096 and with 0.3 mrad of noise.
    gap = np.asarray(table["q.LShoulderRoll"]) - np.asarray(table["interface.truth.q.LShoulderRoll"])
    assert np.max(np.abs(gap)) < 2 * np.pi / 4096 + 5 * 3e-4
    assert np.all(np.asarray(table["interface.refused"]) == 0)


def test_closed_loop_integrates_from_the_encoders(spawn_robot: Spawn, tmp_path: Path) -> None:
    """`integration: closed_loop` restarts q_d from the measured q each step (q_d = q + q̇_d dt);
    open loop integrates its own desired state, which the sagging arm does not follow."""
    import pyarrow.parquet as pq

    taskqp = str(Path(sys.executable).with_name("taskqp"))
    gaps = {}
    for mode in ("closed_loop", "open_loop"):
        proc = spawn_robot()
        config = tmp_path / f"{mode}.yaml"
        text = CONTROLLER_YAML.format(endpoint=proc.endpoint).replace("duration: 0.6", f"integration: {mode}")
        config.write_text(text + "\nduration: 0.6\n")
        log = tmp_path / f"{mode}.parquet"
        run = subprocess.run(
            [taskqp, "run", str(config), "--log", str(log)], capture_output=True, text=True, timeout=60
        )
        assert run.returncode == 0, run.stderr
        table = pq.read_table(log)
        joint = "LShoulderPitch"
        q, q_d, qdot_d = (np.asarray(table[f"{k}.{joint}"]) for k in ("q", "q_d", "qdot_d"))
        gaps[mode] = np.max(np.abs(q_d - (q + qdot_d * 0.012)))
    assert gaps["closed_loop"] < 1e-12, gaps
    assert gaps["open_loop"] > np.radians(0.5), gaps  # gravity sag separates q from q_d


def test_taskqp_run_stops_with_one_line_when_the_robot_dies(spawn_robot: Spawn, tmp_path: Path) -> None:
    """Killing the robot process mid-run: `taskqp run` says so on one line within its timeout, exits
    2 with no traceback, and the log written so far is complete and readable."""
    import pyarrow.parquet as pq

    proc = spawn_robot()
    config = tmp_path / "long.yaml"
    config.write_text(
        CONTROLLER_YAML.format(endpoint=proc.endpoint).replace("duration: 0.6", "duration: 600")
    )
    log = tmp_path / "long.parquet"
    taskqp = str(Path(sys.executable).with_name("taskqp"))
    run = subprocess.Popen(
        [taskqp, "run", str(config), "--log", str(log)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    said: list[tuple[float, str]] = []  # (arrival time, line) of stderr
    assert run.stderr is not None
    reader = threading.Thread(target=lambda: said.extend((time.monotonic(), line) for line in run.stderr))
    reader.start()
    # Connected and stepping (a fixed sleep was not enough on a loaded machine: the controller was
    # still importing when the robot died, and wrote no log).
    watcher = open_session("controller", endpoint=proc.endpoint)
    seqs: list[int] = []
    sub = watcher.declare_subscriber(
        p.Keys("pepper").state,
        lambda s: seqs.append(p.decode_state(p.JointLayout(JOINTS), s.payload.to_bytes()).seq),
    )
    deadline = time.monotonic() + 120
    while not (seqs and seqs[-1] > 100) and time.monotonic() < deadline and run.poll() is None:
        time.sleep(0.05)
    sub.undeclare()
    watcher.close()
    assert run.poll() is None, said
    proc.popen.kill()
    killed = time.monotonic()
    run.wait(60)  # closing the log and the session: not what is timed
    reader.join(10)
    err = "".join(line for _, line in said)
    # The report, not the process's exit (slower on a loaded machine), within the 2 s timeout and slack
    assert said and said[0][0] - killed < 2.0 + 2.0, (said[0][0] - killed if said else None, err)
    assert run.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "robot process" in lines[0] and "Traceback" not in err, err
    assert pq.read_table(log).num_rows > 50


def _own_sockets() -> list[tuple[str, str, int]]:
    """(protocol, local address, port) of the sockets this process holds, read from /proc."""
    import os
    import struct

    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for proto in ("tcp", "tcp6", "udp", "udp6"):
        with open(f"/proc/net/{proto}") as table:
            for line in table.readlines()[1:]:
                fields = line.split()
                if fields[9] not in inodes:
                    continue
                address, port = fields[1].split(":")
                raw = bytes.fromhex(address)
                if proto.endswith("6"):
                    words = struct.unpack("<4I", raw)
                    text = socket.inet_ntop(socket.AF_INET6, struct.pack(">4I", *words))
                else:
                    text = socket.inet_ntoa(struct.pack("<I", int(address, 16)))
                found.append((proto, text, int(port, 16)))
    return found


def test_default_sessions_use_loopback_only() -> None:
    """The default robot and controller sessions bind nothing but 127.0.0.1 (no multicast scouting,
    no listener on every interface)."""
    from taskqp.zenoh_config import free_loopback_port

    port = free_loopback_port()
    robot = open_session("robot", port=port)
    controller = open_session("controller", port=port)
    try:
        time.sleep(0.5)  # the controller connects
        sockets = _own_sockets()
    finally:
        controller.close()
        robot.close()
    assert ("tcp", "127.0.0.1", port) in sockets, sockets
    assert sockets and all(address in ("127.0.0.1", "::ffff:127.0.0.1") for _, address, _ in sockets), sockets
    assert not any(proto.startswith("udp") for proto, _, _ in sockets), sockets


def test_record_without_rendering_says_so_and_serves_on(tmp_path: Path) -> None:
    """`--record` where offscreen rendering cannot work (here: OSMesa, not installed) prints one line
    and the robot process serves its cycles anyway."""
    import os

    from taskqp.zenoh_config import free_loopback_port

    port = free_loopback_port()
    video = tmp_path / "never.mp4"
    env = {**os.environ, "MUJOCO_GL": "osmesa"}
    sim = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "taskqp.cli",
            "sim",
            "pepper",
            "--port",
            str(port),
            "--max-cycles",
            "3",
            "--record",
            str(video),
        ],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        robot = load_robot("pepper")
        # a robot process starting on a loaded machine takes more than the 10 s default
        config = ZenohInterface.Config(type="zenoh", endpoint=f"tcp/127.0.0.1:{port}", connect_timeout=120)
        interface = ZenohInterface(config, robot.joint_names, DT, robot)
        sensors = interface.start(robot.default_q)
        zeros = np.zeros(robot.nv)
        for _ in range(3):
            interface.write(Command(sensors.q, zeros, zeros, sensors.seq))
            sensors = interface.read()
        interface.stop()
        _, err = sim.communicate(timeout=30)
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    assert sim.returncode == 0, err
    assert sensors.seq == 3
    notes = [line for line in err.splitlines() if "not recording" in line]
    assert len(notes) == 1 and "MUJOCO_GL=osmesa" in notes[0], err
    assert "Traceback" not in err and not video.exists()
