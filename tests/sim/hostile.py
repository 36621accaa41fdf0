"""Hypothesis strategies for hostile messages to a robot process, and the property they must satisfy.

Used by tests/sim/test_fuzz.py (a short deterministic run in CI) and scripts/fuzz_long.py (minutes)."""

from __future__ import annotations

import math
import struct

import numpy as np
from hypothesis import strategies as st

from taskqp import protocol as p

U64_EXTREMES = [0, 1, 2**31 - 1, 2**31, 2**32 - 1, 2**32, 2**53, 2**63 - 1, 2**63, 2**64 - 2, 2**64 - 1]
FLOAT_EXTREMES = [0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, -5e-324, 1.7976931348623157e308, -1e308]


def u64() -> st.SearchStrategy[int]:
    return st.one_of(st.sampled_from(U64_EXTREMES), st.integers(0, 2**64 - 1), st.integers(0, 64))


def floats() -> st.SearchStrategy[float]:
    return st.one_of(st.sampled_from(FLOAT_EXTREMES), st.floats(allow_nan=True, allow_infinity=True))


@st.composite
def header(draw: st.DrawFn, layout: p.JointLayout, kind: int, seq: int, stamp: float) -> bytes:
    """A header whose every field is either the right value or one at its extremes."""
    magic = draw(
        st.sampled_from([p.MAGIC, b"TKQP", b"\x00\x00\x00\x00", b"PQKT"]) | st.binary(min_size=4, max_size=4)
    )
    version = draw(st.sampled_from([p.PROTOCOL_VERSION, 0, 1, 3, 0xFFFF]))
    kind = draw(st.sampled_from([kind, 0, 1, 2, 3, 4, 5, 0xFF]))
    flags = draw(st.sampled_from([0, 0, 1, 0x80, 0xFF]))
    n = draw(st.sampled_from([layout.n, layout.n, 0, max(layout.n - 1, 0), layout.n + 1, 0xFFFF]))
    reserved = draw(st.sampled_from([0, 0, 1, 0xFFFF]))
    joint_hash = draw(st.sampled_from([layout.hash, layout.hash, 0, 0xFFFFFFFF]) | st.integers(0, 2**32 - 1))
    seq = draw(st.sampled_from([seq, seq, seq - 1, seq + 1]).filter(lambda s: 0 <= s < 2**64) | u64())
    stamp = draw(st.sampled_from([stamp, stamp]) | floats())
    send_ns = draw(st.sampled_from([0, 1, -1, -(2**63), 2**63 - 1]))
    return p.HEADER.pack(magic, version, kind, flags, n, reserved, joint_hash, seq, stamp, send_ns)


@st.composite
def command(draw: st.DrawFn, layout: p.JointLayout, seq: int, stamp: float, q: np.ndarray) -> bytes:
    """Anything from random bytes to a command answering (seq, stamp) with a header field or a
    value changed, a wrong length or a huge payload; ``q`` is the posture it asks for."""
    kind = draw(st.sampled_from(["random", "header", "values", "length"]))
    if kind == "random":
        return draw(st.binary(max_size=2000))
    body = np.concatenate([q, np.zeros(2 * layout.n)])
    if kind == "values":
        for _ in range(draw(st.integers(1, 3))):
            body[draw(st.integers(0, body.size - 1))] = draw(floats())
    head = draw(header(layout, p.Kind.COMMAND, seq, stamp)) if kind == "header" else None
    if head is None:
        head = p.HEADER.pack(
            p.MAGIC, p.PROTOCOL_VERSION, p.Kind.COMMAND, 0, layout.n, 0, layout.hash, seq, stamp, 1
        )
    data = head + body.astype("<f8").tobytes()
    if kind == "length":
        change = draw(st.sampled_from(["cut", "pad", "huge", "header only"]))
        if change == "cut":
            data = data[: draw(st.integers(0, len(data) - 1))]
        elif change == "pad":
            data += draw(st.binary(min_size=1, max_size=64))
        elif change == "huge":
            data += bytes(draw(st.sampled_from([4096, 65536, 1 << 20])))
        else:
            data = data[: p.HEADER.size]
    return data


@st.composite
def touch(draw: st.DrawFn, seq: int, stamp: float, links: list[str]) -> bytes:
    """Random bytes, or a touch answering (seq, stamp) with any field at its extremes."""
    if draw(st.booleans()):
        return draw(st.binary(max_size=300))
    values = [draw(floats() | st.floats(-10, 10)) for _ in range(8)]
    name = draw(st.sampled_from([*links, "", "Nose", "\udcff"]) | st.text(max_size=40))
    raw = name.encode("utf-8", "surrogatepass")
    length = draw(st.sampled_from([len(raw), len(raw), 0, 0xFFFF]))
    head = draw(header(p.JointLayout([]), p.Kind.TOUCH, seq, stamp))
    return head + p.TOUCH_FIXED.pack(*values, length) + raw


def same_bits(a: float, b: float) -> bool:
    return struct.pack("<d", a) == struct.pack("<d", b)


def check_admission(window: p.AcceptanceWindow, payload: bytes, newest: tuple[int, float]) -> bool:
    """The property: admit() never raises, counts every refusal by its reason, and accepts only an
    exact, finite, well-formed answer to a state of the window newer than the last accepted.
    Returns whether it was accepted."""
    before_refused, before_last = window.counters.refused, window.last_accepted
    admission = window.admit(payload)
    c = window.counters
    assert c.refused == sum(c.reasons.values())
    if admission.command is None:
        assert admission.reason in p.REFUSALS and c.refused == before_refused + 1
        return False
    msg = admission.command
    assert c.refused == before_refused and msg.seq > before_last
    assert len(payload) == p.command_size(window.layout.n)
    head = p.decode_header(payload)
    assert (head.flags, head.reserved, head.n_joints, head.joint_hash) == (
        0,
        0,
        window.layout.n,
        window.layout.hash,
    )
    seq, stamp = newest
    assert seq - window.window < msg.seq <= seq
    if msg.seq == seq:
        assert same_bits(msg.stamp, stamp)
    assert np.isfinite(msg.q).all() and np.isfinite(msg.qdot).all() and np.isfinite(msg.tau).all()
    return True
