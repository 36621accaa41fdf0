"""The wire format: round trips, the documented sizes, and every mismatch refused with its message."""

from __future__ import annotations

import contextlib
import json
import struct

import numpy as np
import pytest

from taskqp import protocol as p
from taskqp.errors import ConfigError, InterfaceError

JOINTS = ["HeadYaw", "HeadPitch", "LShoulderPitch", "LShoulderRoll"]
LINKS = ["Head", "LBicep", "LForeArm"]


@pytest.fixture
def layout() -> p.JointLayout:
    return p.JointLayout(JOINTS)


def _state(n: int = len(JOINTS)) -> p.StateMsg:
    return p.StateMsg(
        seq=41,
        stamp=0.492,
        q=np.linspace(-1, 1, n),
        counters=p.SafetyCounters(
            11,
            2,
            1,
            dict(p.SafetyCounters().reasons, joints=5, stale=6),
            touches=7,
            touches_refused=8,
            missed_cycles=9,
        ),
        last_applied_seq=40,
        round_trip_ns=81_000,
        holding=True,
        lockstep=True,
        send_ns=123,
    )


def _command(n: int = len(JOINTS)) -> p.CommandMsg:
    rng = np.random.default_rng(0)
    return p.CommandMsg(
        seq=41,
        q=rng.normal(size=n),
        qdot=rng.normal(size=n),
        tau=rng.normal(size=n),
        stamp=0.492,
        send_ns=456,
    )


def test_header_is_40_bytes_and_sizes_match_the_docs(layout: p.JointLayout) -> None:
    assert p.HEADER.size == 40
    assert len(p.encode_state(layout, _state())) == p.state_size(4) == 40 + 88 + 8 * 4
    assert len(p.encode_command(layout, _command())) == p.command_size(4) == 40 + 24 * 4
    # Pepper's 15 controlled joints
    assert p.state_size(15) == 248 and p.command_size(15) == 400


def test_header_fields_at_documented_offsets(layout: p.JointLayout) -> None:
    data = p.encode_state(layout, _state())
    assert data[0:4] == b"TKQP"
    assert struct.unpack_from("<H", data, 4)[0] == p.PROTOCOL_VERSION
    assert data[6] == p.Kind.STATE
    assert struct.unpack_from("<H", data, 8)[0] == 4
    assert struct.unpack_from("<I", data, 12)[0] == p.names_hash(JOINTS)
    assert struct.unpack_from("<Qdq", data, 16) == (41, 0.492, 123)
    assert struct.unpack_from("<IIIIqq", data, 40) == (
        11,
        2,
        1,
        p.STATE_HOLDING | p.STATE_LOCKSTEP,
        40,
        81_000,
    )
    reasons = struct.unpack_from("<10I", data, 72)
    assert (
        reasons == tuple(_state().counters.reasons[r] for r in p.REFUSALS) == (0, 0, 5, 0, 0, 6, 0, 0, 0, 0)
    )
    assert struct.unpack_from("<4I", data, 112) == (7, 8, 9, 0)  # touches, touches refused, missed, reserved
    np.testing.assert_array_equal(np.frombuffer(data, "<f8", offset=128), np.linspace(-1, 1, 4))


def test_state_round_trip(layout: p.JointLayout) -> None:
    sent = _state()
    got = p.decode_state(layout, p.encode_state(layout, sent))
    assert (got.seq, got.stamp, got.counters, got.last_applied_seq, got.round_trip_ns) == (
        41,
        0.492,
        sent.counters,
        40,
        81_000,
    )
    assert got.holding and got.lockstep and got.send_ns == 123
    np.testing.assert_array_equal(got.q, sent.q)
    got.q[0] = 5.0  # decoded arrays are the caller's to modify


def test_command_round_trip_keeps_non_finite_values_for_the_receiver_to_refuse(layout: p.JointLayout) -> None:
    sent = _command()
    sent.q[1] = np.nan
    got = p.decode_command(layout, p.encode_command(layout, sent))
    assert (got.seq, got.stamp, got.send_ns) == (41, 0.492, 456)
    for a, b in ((got.q, sent.q), (got.qdot, sent.qdot), (got.tau, sent.tau)):
        np.testing.assert_array_equal(a, b)


def test_send_time_defaults_to_now(layout: p.JointLayout) -> None:
    msg = _command()
    msg.send_ns = 0
    assert p.decode_command(layout, p.encode_command(layout, msg)).send_ns > 0


def test_touch_round_trip() -> None:
    sent = p.TouchMsg("LForeArm", np.array([0.05, 0.0, 0.01]), np.array([0.0, 0.0, -8.0]), 0.6, 0.05)
    data = p.encode_touch(sent)
    assert len(data) == 40 + 66 + len("LForeArm")
    got = p.decode_touch(data)
    assert (got.link, got.duration, got.ramp) == ("LForeArm", 0.6, 0.05)
    np.testing.assert_array_equal(got.point, sent.point)
    np.testing.assert_array_equal(got.force, sent.force)


@pytest.mark.parametrize(
    ("duration", "ramp", "force", "message"),
    [
        (0.0, 0.0, 1.0, r"duration outside \(0, 600.0\] s"),
        (-1.0, 0.0, 1.0, "duration outside"),
        (float("nan"), 0.0, 1.0, "non-finite"),
        (1e9, 0.0, 1.0, "duration outside"),
        (1.0, 0.6, 1.0, "ramp 0.6 s in and out exceeds the duration"),  # crashed the robot process before
        (1.0, 0.0, 1e6, "force above 500.0 N"),
    ],
)
def test_touch_with_bad_values_is_refused(duration: float, ramp: float, force: float, message: str) -> None:
    data = p.encode_touch(p.TouchMsg("Head", np.zeros(3), np.array([0, 0, force]), duration, ramp))
    with pytest.raises(InterfaceError, match=message):
        p.decode_touch(data)


def test_truth_round_trip_sends_only_links_under_force(layout: p.JointLayout) -> None:
    links = p.JointLayout(LINKS)
    rng = np.random.default_rng(1)
    external = {"LForeArm": rng.normal(size=6)}
    contacts = {"Head": rng.normal(size=3), "LForeArm": rng.normal(size=3)}
    sent = p.TruthMsg(7, 0.084, *rng.normal(size=(4, 4)), external, contacts, 99)
    data = p.encode_truth(layout, links, sent)
    assert len(data) == p.truth_size(4, 2) == 40 + 8 + 8 * 4 * 4 + 80 * 2
    got = p.decode_truth(layout, links, data)
    assert (got.seq, got.stamp, got.send_ns) == (7, 0.084, 99)
    for name in ("q", "motor_q", "qdot", "tau"):
        np.testing.assert_array_equal(getattr(got, name), getattr(sent, name))
    assert sorted(got.external) == ["Head", "LForeArm"]
    np.testing.assert_array_equal(got.external["LForeArm"], external["LForeArm"])
    np.testing.assert_array_equal(got.external["Head"], np.zeros(6))
    for name, force in contacts.items():
        np.testing.assert_array_equal(got.contacts[name], force)
    with pytest.raises(InterfaceError, match="truth link list mismatch"):
        p.decode_truth(layout, p.JointLayout(["Head", "LBicep", "RBicep"]), data)


def test_wrong_version_is_refused_with_both_numbers(layout: p.JointLayout) -> None:
    data = bytearray(p.encode_state(layout, _state()))
    struct.pack_into("<H", data, 4, 1)
    with pytest.raises(InterfaceError, match="protocol version 1 received, 2 expected") as err:
        p.decode_state(layout, bytes(data))
    assert isinstance(err.value, p.ProtocolError) and err.value.seq == 41 and err.value.reason == "version"


def test_other_joint_order_is_refused(layout: p.JointLayout) -> None:
    other = p.JointLayout([JOINTS[1], JOINTS[0], *JOINTS[2:]])
    with pytest.raises(InterfaceError, match=r"joint order hash mismatch: 0x[0-9a-f]{8} received") as err:
        p.decode_command(layout, p.encode_command(other, _command()))
    assert err.value.seq == 41


def test_other_joint_count_is_refused(layout: p.JointLayout) -> None:
    fewer = p.JointLayout(JOINTS[:3])
    with pytest.raises(InterfaceError, match="joint count mismatch: 3 received, 4 expected"):
        p.decode_command(layout, p.encode_command(fewer, _command(3)))


def test_truncated_and_padded_messages_are_refused(layout: p.JointLayout) -> None:
    data = p.encode_command(layout, _command())
    with pytest.raises(InterfaceError, match="command message of 128 bytes, 136 expected for 4 joints"):
        p.decode_command(layout, data[:-8])
    with pytest.raises(InterfaceError, match="144 bytes, 136 expected"):
        p.decode_command(layout, data + bytes(8))
    with pytest.raises(InterfaceError, match="shorter than the 40-byte header"):
        p.decode_command(layout, data[:20])


def test_wrong_kind_and_magic_are_refused(layout: p.JointLayout) -> None:
    with pytest.raises(InterfaceError, match=r"command message expected, kind 1 \(state\) received"):
        p.decode_command(layout, p.encode_state(layout, _state()))
    data = b"XXXX" + p.encode_state(layout, _state())[4:]
    with pytest.raises(InterfaceError, match="not a taskqp message"):
        p.decode_state(layout, data)


def test_encoder_refuses_vectors_of_the_wrong_length(layout: p.JointLayout) -> None:
    with pytest.raises(InterfaceError, match=r"command q has shape \(3,\), \(4,\) expected"):
        p.encode_command(layout, _command(3))


def test_random_bytes_raise_interface_error_never_crash(layout: p.JointLayout) -> None:
    rng = np.random.default_rng(2)
    good = p.encode_state(layout, _state())
    decoders = [
        lambda d: p.decode_state(layout, d),
        lambda d: p.decode_command(layout, d),
        p.decode_touch,
        lambda d: p.decode_truth(layout, p.JointLayout(LINKS), d),
        p.Info.from_json,
    ]
    for _ in range(300):
        n = int(rng.integers(0, 200))
        blobs = [rng.bytes(n), b"TKQP" + rng.bytes(n)]
        # a valid header followed by garbage exercises the body checks too
        blobs.append(good[:40] + rng.bytes(n))
        corrupted = bytearray(good)
        corrupted[int(rng.integers(0, len(good)))] ^= 1 << int(rng.integers(0, 8))
        blobs.append(bytes(corrupted))
        for blob in blobs:
            for decode in decoders:
                with contextlib.suppress(InterfaceError):
                    decode(blob)


def _info() -> p.Info:
    return p.Info(
        robot="pepper",
        joints=list(JOINTS),
        control_dt=0.012,
        clock="lockstep",
        links=LINKS,
        physics_dt=0.001,
        watchdog_cycles=25,
    )


def test_info_round_trip_and_checks(layout: p.JointLayout) -> None:
    info = p.Info.from_json(_info().to_json())
    assert info == _info()
    info.check(layout, 0.012)
    with pytest.raises(InterfaceError, match=r"joint order hash mismatch: robot has \['HeadYaw'"):
        info.check(p.JointLayout(JOINTS[::-1]))
    with pytest.raises(InterfaceError, match=r"control period mismatch: robot 'pepper' runs at 0\.012 s"):
        info.check(layout, 0.005)


def test_info_from_another_protocol_version_is_refused() -> None:
    data = json.loads(_info().to_json())
    data["protocol"] = 1
    with pytest.raises(InterfaceError, match="protocol version 1 received, 2 expected"):
        p.Info.from_json(json.dumps(data).encode())
    data["protocol"] = 2
    data["joint_hash"] = 0
    with pytest.raises(InterfaceError, match="joint_hash does not match"):
        p.Info.from_json(json.dumps(data).encode())
    with pytest.raises(InterfaceError, match="malformed info reply"):
        p.Info.from_json(b"[1, 2]")


def test_keys_live_under_the_robot_prefix() -> None:
    keys = p.Keys("pepper")
    assert [
        keys.state,
        keys.command,
        keys.touch,
        keys.truth,
        keys.info,
        keys.alive_robot,
        keys.alive_controller,
    ] == [
        f"taskqp/pepper/{k}"
        for k in ("state", "command", "touch", "truth", "info", "alive/robot", "alive/controller")
    ]
    with pytest.raises(ConfigError, match="key expression"):
        p.Keys("pep/per")
