"""etc/zenoh/secure/: mutual TLS and access control on loopback, with a certificate authority made
by the test (scripts/make_certs.sh; nothing is committed)."""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh

from taskqp import protocol as p
from taskqp.interfaces.zenoh import query_info
from taskqp.sim.cli import etc_dir
from taskqp.zenoh_config import free_loopback_port, open_session
from tests.sim.rawclient import JOINTS, LAYOUT, RawClient, command_bytes

SECURE = etc_dir() / "zenoh" / "secure"
MAKE_CERTS = Path(__file__).resolve().parents[2] / "scripts" / "make_certs.sh"
DEG = np.pi / 180


@pytest.fixture
def certs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """tmp_path/certs with a CA and the robot, controller and intruder identities; the working
    directory is tmp_path, where the configurations look for certs/."""
    subprocess.run(
        ["bash", str(MAKE_CERTS), str(tmp_path / "certs"), "robot", "controller", "intruder"], check=True
    )
    # The intruder has a certificate of the same CA: it passes mutual TLS, only access control stops it.
    intruder = (SECURE / "controller.json5").read_text().replace("certs/controller.", "certs/intruder.")
    (tmp_path / "intruder.json5").write_text(intruder)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_only_the_controller_identity_commands_the_robot(
    spawn_robot: Callable[..., Any], certs: Path
) -> None:
    robot = spawn_robot("--realtime", "--zenoh-config", str(SECURE / "robot.json5"), cwd=certs)
    endpoint = f"tls/127.0.0.1:{robot.port}"
    ours = RawClient(endpoint, config=str(SECURE / "controller.json5"))
    yaw = JOINTS.index("HeadYaw")
    start = ours.latest()
    intruder = open_session("controller", certs / "intruder.json5", endpoint=endpoint)
    plain = open_session("controller", endpoint=f"tcp/127.0.0.1:{robot.port}")  # no TLS at all
    try:
        assert query_info(intruder, p.Keys("pepper"), 1.0) is None  # denied
        assert query_info(plain, p.Keys("pepper"), 1.0) is None  # cannot connect
        # Well-formed answers to the newest states, as if the intruder could read them: none arrives.
        rogue = intruder.declare_publisher(p.Keys("pepper").command)
        plain_rogue = plain.declare_publisher(p.Keys("pepper").command)
        moved = start.q.copy()
        moved[yaw] = 1.0
        state = start
        for _ in range(60):
            state = ours.latest(after=state.seq)
            rogue.put(command_bytes(state.seq, state.stamp, moved))
            plain_rogue.put(command_bytes(state.seq, state.stamp, moved))
        after = ours.latest(after=state.seq + 3)
    finally:
        intruder.close()
        plain.close()
    assert (after.last_applied_seq, after.counters.refused) == (-1, 0), after  # never reached the robot
    assert abs(after.q[yaw] - start.q[yaw]) < 3 * DEG  # settling and encoder noise; the intruder asked 57°
    # The controller's identity: its commands are obeyed.
    target = start.q.copy()
    target[yaw] = 0.5
    state, applied = after, 0
    # 80 of our answers applied (not 80 states: on a loaded machine some answers come too late and
    # are refused as stale), within a budget of states
    for _ in range(2000):
        ours.answer(state, target)
        previous, state = state, ours.latest(after=state.seq)
        applied += state.last_applied_seq != previous.last_applied_seq
        if applied == 80:
            break
    ours.close()
    assert applied == 80, f"{applied} answers applied in 2000 states: {state.counters}"
    c = state.counters
    assert c.refused == c.reasons["stale"], c  # late answers only: nothing else of ours was refused
    assert abs(state.q[yaw] - 0.5) < 2 * DEG, state.q[yaw] / DEG


def test_only_the_robot_identity_reaches_the_controller_with_states(
    spawn_robot: Callable[..., Any], certs: Path
) -> None:
    """A controller that also listens (as when the robot connects to it) and an intruder with a
    certificate of the same CA and no access control of its own, connected to it, publishing forged
    states: the controller receives the robot's states and none of the intruder's."""
    robot = spawn_robot("--realtime", "--zenoh-config", str(SECURE / "robot.json5"), cwd=certs)
    listen = f"tls/127.0.0.1:{free_loopback_port()}"
    text = (SECURE / "controller.json5").read_text()
    assert "listen: { endpoints: [] }" in text
    (certs / "listening.json5").write_text(text.replace("endpoints: []", f'endpoints: ["{listen}"]', 1))
    ours = RawClient(f"tls/127.0.0.1:{robot.port}", config=str(certs / "listening.json5"))
    seen: list[int] = []
    watch = ours.session.declare_subscriber(
        p.Keys("pepper").state, lambda s: seen.append(p.decode_header(s.payload.to_bytes()).seq)
    )
    keys = {"private_key": "certs/intruder.key", "certificate": "certs/intruder.pem"}
    tls = {"root_ca_certificate": "certs/ca.pem", "enable_mtls": True}
    tls |= {f"{side}_{part}": path for side in ("listen", "connect") for part, path in keys.items()}
    intruder_config = {
        "mode": "peer",
        "listen": {"endpoints": []},
        "connect": {"endpoints": [listen]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": tls}},
    }
    intruder = zenoh.open(zenoh.Config.from_json5(json.dumps(intruder_config)))
    forged_seq = 10**12
    try:
        deadline = time.monotonic() + 60
        while str(ours.session.info.zid()) not in {str(z) for z in intruder.info.peers_zid()}:
            assert time.monotonic() < deadline, "the intruder never connected to the controller"
            time.sleep(0.05)
        forged = intruder.declare_publisher(p.Keys("pepper").state)
        state = ours.latest()
        fake = p.StateMsg(seq=forged_seq, stamp=0.0, q=np.zeros(len(JOINTS)))
        for _ in range(60):  # for 60 of the robot's states
            forged.put(p.encode_state(LAYOUT, fake))
            state = ours.latest(after=state.seq)
    finally:
        intruder.close()
        watch.undeclare()
        ours.close()
    assert len([s for s in seen if s < forged_seq]) >= 60  # the robot's states arrive
    assert forged_seq not in seen
