"""The taskqp wire protocol between a robot process and a controller (docs/protocol.md).

Every binary message is a 40-byte header followed by a body; all fields are little endian and
naturally aligned, joint vectors are float64 in the robot's joint order. The header carries a CRC32
of the joint names so that a controller built for another joint order is refused on the first
message, not after it has driven the wrong joints. ``info`` (a query reply) is JSON.

Decoding never trusts its input: anything malformed raises :class:`ProtocolError`, an
:class:`~taskqp.errors.InterfaceError` that also carries the header's sequence number when the
header itself could be read, and the refusal reason (one of :data:`REFUSALS`) the robot counts.
Whether a well-formed command answers a state the robot really published is the robot's
:class:`AcceptanceWindow`.
"""

from __future__ import annotations

import json
import math
import re
import struct
import time
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np

from taskqp.errors import ConfigError, InterfaceError

PROTOCOL_VERSION = 2
MAGIC = b"TKQP"

# Why a command (or touch) was refused, in the order the state message carries their counts.
REFUSALS = (
    "malformed",  # shorter than a header, not TKQP, wrong kind or length, bad link name or touch values
    "version",  # another protocol version
    "joints",  # joint count or joint order hash differs (a touch: not 0)
    "reserved",  # header flags or reserved field not 0
    "future",  # seq newer than the newest state published
    "stale",  # seq older than the acceptance window, or than a command already accepted
    "duplicate",  # a second answer to a state already answered
    "stamp",  # stamp not the answered state's (NaN included)
    "non_finite",  # NaN or infinity in q, qdot, tau
    "overflow",  # more commands between two cycles than the robot queues
)
COMMAND_WINDOW = 3  # cycles: a realtime command must answer one of the newest 3 states published
TOUCH_WINDOW = 64  # cycles: a touch must answer one of the newest 64 states (a person types slowly)

# magic, version, kind, flags, joint count, reserved, joint hash, seq, stamp (s), send time (ns)
HEADER = struct.Struct("<4sHBBHHIQdq")
# refused, clamped, watchdog holds, flags, last applied seq, round trip, refusals by reason,
# touches applied, touches refused, missed cycles, reserved
STATE_FIXED = struct.Struct(f"<IIIIqq{len(REFUSALS)}IIIII")
TOUCH_FIXED = struct.Struct("<3d3dddH")  # point, force, duration, ramp, link name length
TRUTH_FIXED = struct.Struct("<HHI")  # entry count, reserved, hash of the robot's link list
TRUTH_ENTRY = struct.Struct("<HH4x6d3d")  # link index, flags, padding, external wrench, contact force
TRUTH_SELF_CONTACT = 1  # truth entry flag: part of the link's contact force comes from another robot link

STATE_HOLDING = 1  # state flags: the watchdog is holding position this cycle
STATE_LOCKSTEP = 2  # the robot's clock waits for the controller

_F8 = np.dtype("<f8")


class Kind(IntEnum):
    STATE = 1
    COMMAND = 2
    TOUCH = 3
    TRUTH = 4


class ProtocolError(InterfaceError):
    """A message that cannot be accepted; ``seq`` is its header's sequence number when readable,
    ``reason`` one of :data:`REFUSALS`."""

    def __init__(self, message: str, seq: int | None = None, reason: str = "malformed") -> None:
        super().__init__(message)
        self.seq = seq
        self.reason = reason


def names_hash(names: Sequence[str]) -> int:
    """CRC32 of the names joined by ``\\n`` (UTF-8): identifies a joint (or link) order."""
    return zlib.crc32("\n".join(names).encode())


class JointLayout:
    """The joint order both ends agree on: names, count and hash."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        self.n = len(self.names)
        self.hash = names_hash(self.names)
        if self.n > 0xFFFF:
            raise InterfaceError(f"{self.n} joints: the protocol carries at most 65535")


# -- key expressions -------------------------------------------------------------------------------
_KEY_SAFE = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass(frozen=True)
class Keys:
    """The key expressions of one robot, all under ``taskqp/<robot>/``."""

    robot: str

    def __post_init__(self) -> None:
        if not _KEY_SAFE.match(self.robot):
            raise ConfigError(
                f"robot name {self.robot!r} cannot be a key expression chunk (use [A-Za-z0-9_.-])"
            )

    @property
    def prefix(self) -> str:
        return f"taskqp/{self.robot}"

    @property
    def state(self) -> str:
        return f"{self.prefix}/state"

    @property
    def command(self) -> str:
        return f"{self.prefix}/command"

    @property
    def touch(self) -> str:
        return f"{self.prefix}/touch"

    @property
    def truth(self) -> str:
        return f"{self.prefix}/truth"

    @property
    def info(self) -> str:
        return f"{self.prefix}/info"

    @property
    def alive_robot(self) -> str:
        return f"{self.prefix}/alive/robot"

    @property
    def alive_controller(self) -> str:
        return f"{self.prefix}/alive/controller"


# -- messages ----------------------------------------------------------------------------------------
@dataclass
class Header:
    kind: int
    n_joints: int
    joint_hash: int
    seq: int
    stamp: float
    send_ns: int
    flags: int = 0
    version: int = PROTOCOL_VERSION
    reserved: int = 0


def _u32(value: int) -> int:
    return min(value, 0xFFFFFFFF)  # a counter saturates rather than breaking the state message


@dataclass
class SafetyCounters:
    """Cumulative since the robot process started."""

    refused: int = 0  # commands not applied, whatever the reason (the sum of ``reasons``)
    clamped: int = 0  # commands applied after clamping into joint limits
    watchdog_holds: int = 0  # cycles held: no command for watchdog_cycles × control_dt s, or controller gone
    reasons: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REFUSALS, 0))  # refused, by reason
    touches: int = 0  # touches applied
    touches_refused: int = 0
    missed_cycles: int = 0  # realtime: ticks skipped because the loop fell a whole cycle behind

    def refuse(self, reason: str) -> None:
        self.reasons[reason] += 1
        self.refused += 1


@dataclass
class StateMsg:
    seq: int  # the robot's cycle
    stamp: float  # s, robot clock
    q: np.ndarray  # encoders, rad
    counters: SafetyCounters = field(default_factory=SafetyCounters)
    last_applied_seq: int = -1  # seq of the last command applied; -1 before the first
    round_trip_ns: int = -1  # state k published → command k received, on the robot's clock; -1 unknown
    holding: bool = False
    lockstep: bool = False
    send_ns: int = 0


@dataclass
class CommandMsg:
    seq: int  # the state's seq this command answers
    q: np.ndarray  # desired positions, rad
    qdot: np.ndarray  # rad/s
    tau: np.ndarray  # N·m
    stamp: float = 0.0  # the answered state's robot time
    send_ns: int = 0


@dataclass
class TouchMsg:
    """An external force on a link, as :meth:`taskqp.sim.robot.SimRobot.apply_touch` takes it."""

    link: str
    point: np.ndarray  # m, 3
    force: np.ndarray  # N, 3
    duration: float  # s
    ramp: float = 0.02  # s


@dataclass
class TruthMsg:
    """Ground truth from the simulator, never available on a real robot (mirrors ``sim.robot.Truth``)."""

    seq: int
    stamp: float
    q: np.ndarray  # true link-side angles, rad
    motor_q: np.ndarray  # motor-side angles, rad
    qdot: np.ndarray  # rad/s
    tau: np.ndarray  # motor torques after saturation, N·m
    external: dict[str, np.ndarray]  # link -> applied wrench (force N, torque N·m about the link COM), world
    contacts: dict[str, np.ndarray]  # link -> summed contact force, N, world (self-contacts included)
    send_ns: int = 0
    self_contacts: frozenset[str] = frozenset()  # links touching another link of the robot


# -- header --------------------------------------------------------------------------------------------
def _pack_header(
    kind: Kind, layout: JointLayout | None, seq: int, stamp: float, send_ns: int, flags: int = 0
) -> bytes:
    n, h = (layout.n, layout.hash) if layout is not None else (0, 0)
    return HEADER.pack(
        MAGIC, PROTOCOL_VERSION, kind, flags, n, 0, h, seq, stamp, send_ns or time.monotonic_ns()
    )


def decode_header(data: bytes) -> Header:
    """The header of any message; checks size, magic and protocol version only."""
    if len(data) < HEADER.size:
        raise ProtocolError(f"message of {len(data)} bytes is shorter than the {HEADER.size}-byte header")
    magic, version, kind, flags, n, reserved, h, seq, stamp, send_ns = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError(f"not a taskqp message (magic {magic!r}, expected {MAGIC!r})")
    if version != PROTOCOL_VERSION:
        raise ProtocolError(
            f"protocol version {version} received, {PROTOCOL_VERSION} expected", seq, "version"
        )
    return Header(kind, n, h, seq, stamp, send_ns, flags, version, reserved)


def check_header(header: Header, kind: Kind, layout: JointLayout | None) -> None:
    """Kind, reserved fields and joint layout (a ``touch`` carries none: count and hash 0)."""
    if header.kind != kind:
        name = Kind(header.kind).name.lower() if header.kind in Kind._value2member_map_ else "unknown"
        raise ProtocolError(
            f"{kind.name.lower()} message expected, kind {header.kind} ({name}) received", header.seq
        )
    if header.flags or header.reserved:
        raise ProtocolError(
            f"header flags {header.flags} and reserved {header.reserved} must be 0", header.seq, "reserved"
        )
    n, h = (layout.n, layout.hash) if layout is not None else (0, 0)
    if header.n_joints != n:
        raise ProtocolError(
            f"joint count mismatch: {header.n_joints} received, {n} expected", header.seq, "joints"
        )
    if header.joint_hash != h:
        names = list(layout.names) if layout is not None else []
        raise ProtocolError(
            f"joint order hash mismatch: 0x{header.joint_hash:08x} received, 0x{h:08x} expected for {names}",
            header.seq,
            "joints",
        )


def _checked_header(data: bytes, kind: Kind, layout: JointLayout | None, body: int | None) -> Header:
    """Header checks in the order a reader needs them; ``body=None`` leaves the length to the caller."""
    header = decode_header(data)
    check_header(header, kind, layout)
    if body is not None and len(data) != HEADER.size + body:
        raise ProtocolError(
            f"{kind.name.lower()} message of {len(data)} bytes, {HEADER.size + body} expected"
            + (f" for {layout.n} joints" if layout is not None else ""),
            header.seq,
        )
    return header


def _vector(value: np.ndarray, n: int, what: str) -> bytes:
    array = np.asarray(value, dtype=_F8)
    if array.shape != (n,):
        raise ProtocolError(f"{what} has shape {array.shape}, ({n},) expected")
    return array.tobytes()


def _read(data: bytes, offset: int, count: int) -> np.ndarray:
    return np.frombuffer(data, dtype=_F8, count=count, offset=offset).copy()


# -- state -------------------------------------------------------------------------------------------
def state_size(n_joints: int) -> int:
    return HEADER.size + STATE_FIXED.size + 8 * n_joints


def encode_state(layout: JointLayout, msg: StateMsg) -> bytes:
    flags = (STATE_HOLDING if msg.holding else 0) | (STATE_LOCKSTEP if msg.lockstep else 0)
    c = msg.counters
    counts = [c.refused, c.clamped, c.watchdog_holds, *map(c.reasons.__getitem__, REFUSALS)]
    counts += (c.touches, c.touches_refused, c.missed_cycles)
    if max(counts) > 0xFFFFFFFF:  # rare: saturate only then (this runs every cycle)
        counts = [_u32(v) for v in counts]
    return b"".join(
        (
            _pack_header(Kind.STATE, layout, msg.seq, msg.stamp, msg.send_ns),
            STATE_FIXED.pack(*counts[:3], flags, msg.last_applied_seq, msg.round_trip_ns, *counts[3:], 0),
            _vector(msg.q, layout.n, "state q"),
        )
    )


def decode_state(layout: JointLayout, data: bytes) -> StateMsg:
    h = _checked_header(data, Kind.STATE, layout, STATE_FIXED.size + 8 * layout.n)
    refused, clamped, holds, flags, last, rtt, *rest = STATE_FIXED.unpack_from(data, HEADER.size)
    reasons = dict(zip(REFUSALS, rest[: len(REFUSALS)], strict=True))
    touches, touches_refused, missed, _ = rest[len(REFUSALS) :]
    q = _read(data, HEADER.size + STATE_FIXED.size, layout.n)
    return StateMsg(
        h.seq,
        h.stamp,
        q,
        SafetyCounters(refused, clamped, holds, reasons, touches, touches_refused, missed),
        last,
        rtt,
        bool(flags & STATE_HOLDING),
        bool(flags & STATE_LOCKSTEP),
        h.send_ns,
    )


# -- command -----------------------------------------------------------------------------------------
def command_size(n_joints: int) -> int:
    return HEADER.size + 24 * n_joints


def encode_command(layout: JointLayout, msg: CommandMsg) -> bytes:
    return b"".join(
        (
            _pack_header(Kind.COMMAND, layout, msg.seq, msg.stamp, msg.send_ns),
            _vector(msg.q, layout.n, "command q"),
            _vector(msg.qdot, layout.n, "command qdot"),
            _vector(msg.tau, layout.n, "command tau"),
        )
    )


def decode_command(layout: JointLayout, data: bytes) -> CommandMsg:
    """A command as sent; whether its values are finite is the receiver's safety check."""
    return _command_body(layout, decode_header(data), data)[0]


def _command_body(layout: JointLayout, h: Header, data: bytes) -> tuple[CommandMsg, np.ndarray]:
    """The command of ``data`` whose header ``h`` was decoded (and not yet checked), and the one
    array its q, qdot and tau are views of."""
    check_header(h, Kind.COMMAND, layout)
    if len(data) != HEADER.size + 24 * layout.n:
        raise ProtocolError(
            f"command message of {len(data)} bytes, {HEADER.size + 24 * layout.n} expected "
            f"for {layout.n} joints",
            h.seq,
        )
    n = layout.n
    block = _read(data, HEADER.size, 3 * n)
    return CommandMsg(h.seq, block[:n], block[n : 2 * n], block[2 * n :], h.stamp, h.send_ns), block


@dataclass
class Admission:
    """What :meth:`AcceptanceWindow.admit` decided about one command."""

    command: CommandMsg | None  # None: refused
    reason: str | None = None  # one of REFUSALS when refused
    message: str = ""
    answers: int | None = None  # seq of the published state it answers (even if refused for its content)
    state_sent_ns: int | None = None  # when that state was published, robot's monotonic clock


class AcceptanceWindow:
    """The robot's acceptance rule (docs/protocol.md, "Accepting a command"), shared with bridges.

    A command is accepted only if it answers, with that state's exact stamp, one of the ``window``
    newest states the robot published, is newer than every command accepted before, and is well
    formed with finite values. Everything else is refused and counted by reason in ``counters``;
    no field value raises. A touch must answer a published state the same way (duplicates allowed).
    """

    def __init__(self, layout: JointLayout, window: int, counters: SafetyCounters | None = None) -> None:
        self.layout = layout
        self.window = window
        self.counters = counters or SafetyCounters()
        self._published: dict[int, tuple[float, int]] = {}  # seq -> (stamp, last send ns), recent states
        self._history = max(window, TOUCH_WINDOW)
        self.newest = -1  # seq of the newest state published
        self.last_accepted = -1  # seq answered by the newest command accepted

    def published(self, seq: int, stamp: float, send_ns: int) -> None:
        """Record a state as sent (again, when republished: the round trip counts from the last send)."""
        self._published[seq] = (stamp, send_ns)
        self.newest = max(self.newest, seq)
        # States are published in order of seq, so the oldest entries come first (a scan of all of
        # them cost ~10 µs a cycle).
        published, oldest = self._published, self.newest - self._history
        while (first := next(iter(published))) <= oldest:
            del published[first]

    def _identity(self, header: Header, duplicates: bool) -> ProtocolError | None:
        """Whether ``header`` answers a state published recently: a command one of the newest
        ``window`` and newer than the last accepted, a touch one of the newest TOUCH_WINDOW."""
        seq = header.seq
        if seq > self.newest:
            return ProtocolError(f"seq {seq} is newer than the newest state {self.newest}", seq, "future")
        oldest = self.newest - (TOUCH_WINDOW if duplicates else self.window)
        if seq <= oldest or seq not in self._published or (not duplicates and seq < self.last_accepted):
            return ProtocolError(
                f"seq {seq} answers a state too old (newest {self.newest}, window {self.window}, "
                f"last accepted {self.last_accepted})",
                seq,
                "stale",
            )
        if not duplicates and seq == self.last_accepted:
            return ProtocolError(f"state {seq} was already answered", seq, "duplicate")
        stamp = self._published[seq][0]
        if not (header.stamp == stamp and math.copysign(1, header.stamp) == math.copysign(1, stamp)):
            # bit for bit: NaN never matches, -0.0 is not 0.0
            return ProtocolError(f"stamp {header.stamp!r} is not state {seq}'s ({stamp!r})", seq, "stamp")
        return None

    def admit(self, payload: bytes) -> Admission:
        """Decide on one command, counting a refusal by its reason."""
        try:
            header = decode_header(payload)
            if header.kind != Kind.COMMAND:
                check_header(header, Kind.COMMAND, self.layout)
            error = self._identity(header, duplicates=False)
            if error is not None:
                raise error
            answers, sent = header.seq, self._published[header.seq][1]
        except ProtocolError as exc:
            return self._refuse(exc)
        try:
            msg, values = _command_body(self.layout, header, payload)
            if not np.isfinite(values).all():  # q, qdot and tau at once
                raise ProtocolError(f"command {msg.seq} has non-finite values", msg.seq, "non_finite")
        except ProtocolError as exc:
            refused = self._refuse(exc)
            refused.answers, refused.state_sent_ns = answers, sent
            return refused
        self.last_accepted = msg.seq
        return Admission(msg, answers=answers, state_sent_ns=sent)

    def admit_touch(self, payload: bytes, links: Sequence[str]) -> TouchMsg | ProtocolError:
        """A touch that answers a published state and names one of ``links``, or why not (counted)."""
        try:
            touch = decode_touch(payload)
            error = self._identity(decode_header(payload), duplicates=True)
            if error is not None:
                raise error
            if touch.link not in links:
                raise ProtocolError(f"touch on unknown link {touch.link!r}", reason="malformed")
        except ProtocolError as exc:
            self.counters.touches_refused += 1
            return exc
        self.counters.touches += 1
        return touch

    def _refuse(self, exc: ProtocolError) -> Admission:
        self.counters.refuse(exc.reason)
        return Admission(None, exc.reason, str(exc))


# -- touch -------------------------------------------------------------------------------------------
TOUCH_MAX_FORCE = 500.0  # N: more would not be a touch, and would make the physics diverge
TOUCH_MAX_POINT = 2.0  # m from the link origin
TOUCH_MAX_DURATION = 600.0  # s


def encode_touch(msg: TouchMsg, seq: int = 0, stamp: float = 0.0) -> bytes:
    """``seq`` and ``stamp``: of a state the robot published (the acceptance rule)."""
    name = msg.link.encode()
    if not name or len(name) > 0xFFFF:
        raise ProtocolError(f"touch link name of {len(name)} bytes (1..65535 allowed)")
    point = np.asarray(msg.point, dtype=float).reshape(-1)
    force = np.asarray(msg.force, dtype=float).reshape(-1)
    if point.shape != (3,) or force.shape != (3,):
        raise ProtocolError("touch point and force must have 3 components each")
    fixed = TOUCH_FIXED.pack(*point, *force, msg.duration, msg.ramp, len(name))
    return _pack_header(Kind.TOUCH, None, seq, stamp, 0) + fixed + name


def decode_touch(data: bytes) -> TouchMsg:
    h = _checked_header(data, Kind.TOUCH, None, None)
    if len(data) < HEADER.size + TOUCH_FIXED.size:
        raise ProtocolError(
            f"touch message of {len(data)} bytes, at least {HEADER.size + TOUCH_FIXED.size} expected", h.seq
        )
    *values, n_name = TOUCH_FIXED.unpack_from(data, HEADER.size)
    _checked_header(data, Kind.TOUCH, None, TOUCH_FIXED.size + n_name)
    try:
        link = data[HEADER.size + TOUCH_FIXED.size :].decode()
    except UnicodeDecodeError:
        raise ProtocolError("touch link name is not UTF-8", h.seq) from None
    duration, ramp = values[6], values[7]
    point, force = np.array(values[0:3]), np.array(values[3:6])
    if not all(math.isfinite(v) for v in values) or not 0 < duration <= TOUCH_MAX_DURATION:
        raise ProtocolError(
            f"touch on {link!r}: non-finite values or duration outside (0, {TOUCH_MAX_DURATION}] s", h.seq
        )
    if not 0 <= 2 * ramp <= duration:
        raise ProtocolError(f"touch on {link!r}: ramp {ramp} s in and out exceeds the duration", h.seq)
    if np.linalg.norm(force) > TOUCH_MAX_FORCE or np.linalg.norm(point) > TOUCH_MAX_POINT:
        raise ProtocolError(
            f"touch on {link!r}: force above {TOUCH_MAX_FORCE} N or point beyond {TOUCH_MAX_POINT} m", h.seq
        )
    return TouchMsg(link, point, force, duration, ramp)


# -- truth -------------------------------------------------------------------------------------------
def truth_size(n_joints: int, n_entries: int) -> int:
    """Bytes of a truth message with ``n_entries`` links under force (the others are not sent)."""
    return HEADER.size + TRUTH_FIXED.size + 32 * n_joints + TRUTH_ENTRY.size * n_entries


def encode_truth(layout: JointLayout, links: JointLayout, msg: TruthMsg) -> bytes:
    """``links`` is the robot's link list (``Info.links``); only links with a force are sent."""
    names = sorted(set(msg.external) | set(msg.contacts), key=links.names.index)
    zero6, zero3 = np.zeros(6), np.zeros(3)
    entries = [
        TRUTH_ENTRY.pack(
            links.names.index(name),
            TRUTH_SELF_CONTACT if name in msg.self_contacts else 0,
            *msg.external.get(name, zero6),
            *msg.contacts.get(name, zero3),
        )
        for name in names
    ]
    return b"".join(
        (
            _pack_header(Kind.TRUTH, layout, msg.seq, msg.stamp, msg.send_ns),
            TRUTH_FIXED.pack(len(entries), 0, links.hash),
            _vector(msg.q, layout.n, "truth q"),
            _vector(msg.motor_q, layout.n, "truth motor_q"),
            _vector(msg.qdot, layout.n, "truth qdot"),
            _vector(msg.tau, layout.n, "truth tau"),
            *entries,
        )
    )


def decode_truth(layout: JointLayout, links: JointLayout, data: bytes) -> TruthMsg:
    h = _checked_header(data, Kind.TRUTH, layout, None)
    if len(data) < truth_size(layout.n, 0):
        raise ProtocolError(
            f"truth message of {len(data)} bytes, at least {truth_size(layout.n, 0)} expected", h.seq
        )
    n_entries, _, links_hash = TRUTH_FIXED.unpack_from(data, HEADER.size)
    if links_hash != links.hash:
        raise ProtocolError(
            f"truth link list mismatch: 0x{links_hash:08x} received, 0x{links.hash:08x} "
            f"expected for {list(links.names)}",
            h.seq,
        )
    _checked_header(data, Kind.TRUTH, layout, truth_size(layout.n, n_entries) - HEADER.size)
    n = layout.n
    vectors = _read(data, HEADER.size + TRUTH_FIXED.size, 4 * n)
    external: dict[str, np.ndarray] = {}
    contacts: dict[str, np.ndarray] = {}
    self_contacts = set()
    offset = truth_size(layout.n, 0)
    for _ in range(n_entries):
        index, flags, *values = TRUTH_ENTRY.unpack_from(data, offset)
        offset += TRUTH_ENTRY.size
        if index >= links.n:
            raise ProtocolError(f"truth entry for link index {index}, the robot has {links.n} links", h.seq)
        external[links.names[index]] = np.array(values[:6])
        contacts[links.names[index]] = np.array(values[6:])
        if flags & TRUTH_SELF_CONTACT:
            self_contacts.add(links.names[index])
    return TruthMsg(
        h.seq,
        h.stamp,
        vectors[:n],
        vectors[n : 2 * n],
        vectors[2 * n : 3 * n],
        vectors[3 * n :],
        external,
        contacts,
        h.send_ns,
        frozenset(self_contacts),
    )


# -- info --------------------------------------------------------------------------------------------
@dataclass
class InfoLimits:
    """Per joint, in ``Info.joints`` order: what the robot clamps commands into (position) and what its
    actuators can do. Units rad, rad/s, N·m; ``inf`` (JSON ``null``) where there is no limit."""

    lower: list[float]
    upper: list[float]
    velocity: list[float]
    effort: list[float]

    def to_dict(self) -> dict[str, list[float | None]]:
        return {k: [v if math.isfinite(v) else None for v in getattr(self, k)] for k in _LIMIT_KEYS}

    @classmethod
    def from_dict(cls, data: Any, n: int) -> InfoLimits:
        if not isinstance(data, dict):
            raise ValueError("limits is not an object")
        values: dict[str, list[float]] = {}
        for key in _LIMIT_KEYS:
            column = data[key]
            if not isinstance(column, list) or len(column) != n:
                raise ValueError(f"limits.{key} must list one value per joint ({n})")
            values[key] = [math.inf if v is None else float(v) for v in column]
        if any(math.isnan(v) for column in values.values() for v in column):
            raise ValueError("limits contain NaN")
        return cls(**values)


_LIMIT_KEYS = ("lower", "upper", "velocity", "effort")


@dataclass
class Info:
    """The robot process's self-description, the reply to a query on ``taskqp/<robot>/info``."""

    robot: str
    joints: list[str]
    control_dt: float  # s, the robot's cycle
    clock: str  # "lockstep" or "realtime"
    links: list[str] = field(default_factory=list)  # what truth entries index; the links one can touch
    physics_dt: float | None = None
    watchdog_cycles: int | None = None  # the watchdog holds after watchdog_cycles × control_dt s of silence
    limits: InfoLimits | None = None
    latency_cycles: int | None = None  # the answer to state k is used during cycle k + latency_cycles
    command_window: int = COMMAND_WINDOW  # realtime: commands must answer one of this many newest states
    protocol: int = PROTOCOL_VERSION

    def to_json(self) -> bytes:
        data: dict[str, Any] = {
            "protocol": self.protocol,
            "robot": self.robot,
            "joints": self.joints,
            "joint_hash": names_hash(self.joints),
            "control_dt": self.control_dt,
            "physics_dt": self.physics_dt,
            "clock": self.clock,
            "watchdog_cycles": self.watchdog_cycles,
            "latency_cycles": self.latency_cycles,
            "command_window": self.command_window,
            "limits": self.limits.to_dict() if self.limits is not None else None,
            "links": self.links,
        }
        return json.dumps(data).encode()

    @classmethod
    def from_json(cls, payload: bytes) -> Info:
        try:
            data = json.loads(payload)
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
            if data.get("protocol") != PROTOCOL_VERSION:
                raise ProtocolError(
                    f"protocol version {data.get('protocol')} received, {PROTOCOL_VERSION} expected"
                )
            joints = [str(j) for j in data["joints"]]
            limits = data.get("limits")
            info = cls(
                robot=str(data["robot"]),
                joints=joints,
                control_dt=float(data["control_dt"]),
                clock=str(data["clock"]),
                links=[str(x) for x in data.get("links", [])],
                physics_dt=data.get("physics_dt"),
                watchdog_cycles=data.get("watchdog_cycles"),
                limits=InfoLimits.from_dict(limits, len(joints)) if limits is not None else None,
                latency_cycles=data.get("latency_cycles"),
                command_window=int(data.get("command_window", COMMAND_WINDOW)),
                protocol=int(data["protocol"]),
            )
        except ProtocolError:
            raise
        except (ValueError, KeyError, TypeError) as exc:
            raise ProtocolError(f"malformed info reply: {exc}") from None
        if data.get("joint_hash") != names_hash(info.joints):
            raise ProtocolError("malformed info reply: joint_hash does not match its joint list")
        return info

    def check(self, layout: JointLayout, timestep: float | None = None) -> None:
        """Refuse a robot whose joint order or control period differs from the controller's."""
        if tuple(self.joints) != layout.names:
            raise InterfaceError(
                f"joint order hash mismatch: robot has {self.joints}, controller expects {list(layout.names)}"
            )
        if timestep is not None and abs(self.control_dt - timestep) > 1e-9:
            raise InterfaceError(
                f"control period mismatch: robot {self.robot!r} runs at {self.control_dt} s, "
                f"the controller at {timestep} s"
            )
