"""``zenoh``: the controller's end of the robot link (docs/protocol.md, docs/zenoh.md).

``start`` opens a Zenoh session, asks the robot process for its ``info`` and refuses a robot whose
protocol version, joint order or control period differs from the controller's, then waits for the
first state. ``read`` blocks until the robot's next state: the robot drives the clock. It raises
:class:`~taskqp.errors.InterfaceError` when no state arrives within ``timeout`` or when the robot's
liveliness token disappears, so a stopped robot process never hangs the controller; with
``on_robot_lost: wait`` it says so in one line instead and waits for the robot process to come back,
then returns its first state flagged ``extra["resumed"]`` (the controller restarts from it).
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from typing import Annotated, Any, Literal

import numpy as np
import zenoh
from pydantic import Field

from taskqp import protocol as p
from taskqp.errors import InterfaceError
from taskqp.interfaces.base import Command, InterfaceConfig, RobotInterface, Sensors
from taskqp.zenoh_config import DEFAULT_ENDPOINT, open_session

_INFO_QUERY_TIMEOUT = 0.5  # s per attempt; start() retries until connect_timeout
_TRUTH_WAIT = 0.05  # s a read() waits for the truth of its cycle (it follows the state within ~0.1 ms)


def query_info(session: zenoh.Session, keys: p.Keys, timeout: float) -> p.Info | None:
    """The robot's :class:`~taskqp.protocol.Info`, retrying until ``timeout`` s; None if nobody answered."""
    deadline = time.monotonic() + timeout
    while True:
        for reply in session.get(keys.info, timeout=min(_INFO_QUERY_TIMEOUT, max(timeout, 0.01))):
            if reply.ok is not None:
                return p.Info.from_json(reply.ok.payload.to_bytes())
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.05)  # no route yet: the link is still being established


class ZenohInterface(RobotInterface):
    """A robot process (``taskqp sim``, or a bridge to a real robot) reached over Zenoh."""

    drives_clock = True

    class Config(InterfaceConfig):
        type: Literal["zenoh"]
        robot: str | None = None  # key prefix taskqp/<robot>/; default: the robot module's name
        zenoh_config: str | None = None  # JSON5 file; default: loopback peer (etc/zenoh/controller.json5)
        endpoint: str = DEFAULT_ENDPOINT  # where the robot listens; overrides the file's only when written
        timeout: Annotated[float, Field(gt=0)] = 2.0  # s without a state before read() fails
        connect_timeout: Annotated[float, Field(gt=0)] = 10.0  # s for the robot to answer at start
        # Also read the simulator's ground truth and log it (interface.truth.*): for evaluating
        # observers against what really happened. The controller's tasks never see it.
        truth: bool = False
        # When the robot process leaves or stops publishing: raise (the run exits with one line), or
        # say so in one line and wait for it to come back, then resume from its new state.
        on_robot_lost: Literal["exit", "wait"] = "exit"

    def __init__(self, config: InterfaceConfig, joint_names: list[str], timestep: float, robot: Any) -> None:
        super().__init__(config, joint_names, timestep, robot)
        assert isinstance(config, ZenohInterface.Config)
        self.cfg = config
        name = config.robot or (robot.module.name if robot is not None else None)
        if name is None:
            raise InterfaceError("zenoh interface: no robot name (set interface.robot)")
        self.keys = p.Keys(name)
        self.layout = p.JointLayout(joint_names)
        self.info: p.Info | None = None
        self._session: zenoh.Session | None = None
        self._closed = threading.Event()
        self._robot_left = False
        self._tick = min(0.05, config.timeout / 10)  # s, how late a timeout may be noticed
        # Wake-ups are sent only while a read blocks: queued while nobody reads, they would fill the
        # ring and push out the states behind them (a robot's last state among them).
        self._blocked = False
        # start()'s state, returned again by a read() that comes before any write(): the controller loop
        # reads at the top of every step, the first included, and a lockstep robot sends nothing new until
        # that state is answered.
        self._pending: Sensors | None = None
        self._last_seq = -1
        self._stamps: dict[int, float] = {}  # seq -> stamp of the states returned lately (commands echo it)
        self._skipped = 0

    # -- lifecycle -----------------------------------------------------------------------------------
    def start(self, initial_q: np.ndarray) -> Sensors:
        # Restartable: a new wake thread, and the robot's current state is new to this run.
        self._closed.clear()
        self._robot_left, self._last_seq, self._skipped = False, -1, 0
        self._stamps.clear()
        explicit = "endpoint" in self.cfg.model_fields_set or self.cfg.zenoh_config is None
        self._session = open_session(
            "controller", self.cfg.zenoh_config, endpoint=self.cfg.endpoint if explicit else None
        )
        s, k = self._session, self.keys
        try:
            # A Rust ring channel read by a blocking recv(), not a Python callback: one thread hop less
            # per cycle, and a stalled controller finds the newest states, not a blocked network thread.
            self._states = s.declare_subscriber(k.state, zenoh.handlers.RingChannel(64))
            if self.cfg.truth:  # before the first state, so that truth 0 is not missed
                self._truths = s.declare_subscriber(k.truth, zenoh.handlers.RingChannel(64))
            threading.Thread(target=self._wake, name="taskqp-zenoh-wake", daemon=True).start()
            self._where = self.cfg.endpoint if explicit else self.cfg.zenoh_config
            self._connect(self.cfg.connect_timeout)
            # history: a token declared before this subscriber is reported too (a plain query can miss it)
            # Kept: a dropped token is undeclared (the robot then saw its controller leave at once).
            self._alive_sub = s.liveliness().declare_subscriber(
                k.alive_robot, self._on_robot_alive, history=True
            )
            self._publisher = s.declare_publisher(
                k.command, express=True, congestion_control=zenoh.CongestionControl.BLOCK
            )
            self._token = s.liveliness().declare_token(k.alive_controller)
            # The first truth may come with the robot's next republish of state 0 (every 0.1 s).
            self._pending = self._received(self._next(self.cfg.connect_timeout), truth_wait=0.3)
        except BaseException:
            self.stop()
            raise
        return self._pending

    def _connect(self, timeout: float | None) -> None:
        """Ask the robot for its info (until ``timeout`` s, forever if None) and check it."""
        assert self._session is not None
        info = None
        while info is None:
            info = query_info(self._session, self.keys, timeout if timeout is not None else 1.0)
            if info is None and timeout is not None:
                raise InterfaceError(
                    f"no robot process answered on {self.keys.info} within {timeout} s "
                    f"({self._where}); start one with `taskqp sim {self.keys.robot}`"
                )
            if info is None and (self._closed.is_set() or self.stop_requested()):  # waiting for ever
                raise InterfaceError(f"stopped while waiting for the robot process on {self.keys.prefix}")
        info.check(self.layout, self.timestep)
        self.info = info
        self.latency_cycles = info.latency_cycles  # what plugins read as ctrl.interface.latency_cycles
        self._links = p.JointLayout(info.links)

    def read(self) -> Sensors:
        if self._session is None:
            raise InterfaceError("zenoh interface: read() before start() or after stop()")
        if self._pending is not None:
            sensors, self._pending = self._pending, None
            return self._received(self._newest(sensors))
        try:
            return self._received(self._newest(self._next(self.cfg.timeout)))
        except InterfaceError as exc:
            if self.cfg.on_robot_lost == "exit" or isinstance(exc, p.ProtocolError):
                raise
            return self._received(self._resume(exc))

    def _resume(self, lost: InterfaceError) -> Sensors:
        """Say that the robot is lost, wait for a robot process to serve again, return its first state."""
        print(
            f"taskqp: {lost}; waiting for it to come back (on_robot_lost: wait)", file=sys.stderr, flush=True
        )
        self._connect(None)  # the same checks as at start: a different robot is refused
        self._robot_left = False
        self._last_seq = -1  # a new process counts from 0
        self._stamps.clear()
        while True:
            try:
                sensors = self._next(self.cfg.timeout)
                break
            except InterfaceError:
                if self._closed.is_set() or self.stop_requested():
                    raise
        print(f"taskqp: robot process on {self.keys.prefix} is back at cycle {sensors.seq}", file=sys.stderr)
        sensors.extra["resumed"] = True
        return sensors

    def _received(self, sensors: Sensors, truth_wait: float = _TRUTH_WAIT) -> Sensors:
        """Remember ``sensors`` for the log, with the ground truth of the same cycle when asked."""
        self._last = sensors
        if self.cfg.truth:
            # A lockstep robot waits for our answer anyway: wait for its truth as long as for a state
            # (on a loaded machine it can come more than 50 ms after the state).
            assert self.info is not None
            wait = max(truth_wait, self.cfg.timeout) if self.info.clock == "lockstep" else truth_wait
            self._truth = self._truth_for(sensors.seq, wait)
        return sensors

    def _truth_for(self, seq: int, wait: float) -> p.TruthMsg | None:
        """The truth of cycle ``seq``: the robot publishes it right after the state, so wait briefly."""
        deadline = time.monotonic() + wait
        while True:
            sample = self._truths.try_recv()
            if sample is None:
                if time.monotonic() > deadline:
                    return None
                time.sleep(1e-4)
                continue
            msg = p.decode_truth(self.layout, self._links, sample.payload.to_bytes())
            if msg.seq >= seq:
                return msg if msg.seq == seq else None

    def _truth_values(self) -> dict[str, float]:
        t = self._truth
        values: dict[str, float] = {}
        for i, joint in enumerate(self.joint_names):
            values[f"truth.q.{joint}"] = float(t.q[i]) if t is not None else math.nan
            values[f"truth.tau.{joint}"] = float(t.tau[i]) if t is not None else math.nan
        for link in self._links.names:  # only links under force are sent: the others are at 0 N
            external = t.external.get(link, np.zeros(6)) if t is not None else np.full(6, math.nan)
            contact = t.contacts.get(link, np.zeros(3)) if t is not None else np.full(3, math.nan)
            values[f"truth.external.{link}"] = float(np.linalg.norm(external[:3]))
            values[f"truth.contact.{link}"] = float(np.linalg.norm(contact))
        return values

    @property
    def truth(self) -> p.TruthMsg | None:
        """The ground truth of the cycle last read (with ``truth``; None if not asked for or missed)."""
        return self._truth if self.cfg.truth else None

    def log_values(self) -> dict[str, float]:
        """Safety counters and link latency of the robot process; with ``truth``, what really happened:
        true link angles (rad), motor torques (N·m), and per link the external and contact force (N)."""
        extra = self._last.extra
        values = {
            "refused": float(extra["refused"]),
            "clamped": float(extra["clamped"]),
            "watchdog_holds": float(extra["watchdog_holds"]),
            "missed_cycles": float(extra["missed_cycles"]),
            "latency_us": extra["latency_ns"] * 1e-3,
        }
        values.update({f"refused.{reason}": float(n) for reason, n in extra["refusals"].items()})
        if self.cfg.truth:
            values.update(self._truth_values())
        return values

    def write(self, command: Command) -> None:
        if self._session is None:
            raise InterfaceError("zenoh interface: write() before start() or after stop()")
        self._pending = None
        for name, vector in (("q", command.q), ("qdot", command.qdot), ("tau", command.tau)):
            if math.isfinite(vector.dot(vector)):  # one call; a NaN or inf anywhere makes it non-finite
                continue
            bad = np.flatnonzero(~np.isfinite(vector))  # (or only an overflow of the sum: then none)
            if bad.size:  # the controller holds on a failed QP; this is the last line of defence
                joint = self.joint_names[int(bad[0])]
                raise InterfaceError(
                    f"refusing to send a non-finite command for state {command.seq}: "
                    f"{name}[{joint}] = {vector[bad[0]]}"
                )
        stamp = self._stamps.get(command.seq, math.nan)  # not a state we returned: the robot refuses it
        msg = p.CommandMsg(command.seq, command.q, command.qdot, command.tau, stamp)
        try:
            self._publisher.put(p.encode_command(self.layout, msg))
        except zenoh.ZError as exc:
            raise InterfaceError(f"cannot publish on {self.keys.command}: {exc}") from None

    def stop(self) -> None:
        self._closed.set()
        session, self._session = self._session, None
        if session is not None:
            session.close()  # undeclares the controller's token, subscribers and publisher

    # -- states --------------------------------------------------------------------------------------
    def _poke(self) -> None:
        """Wake a blocked recv() with an empty state sample that never leaves this session."""
        session = self._session
        if session is not None:
            with contextlib.suppress(zenoh.ZError):  # closing
                session.put(self.keys.state, b"", allowed_destination=zenoh.Locality.SESSION_LOCAL)

    def _wake(self) -> None:
        while not self._closed.wait(self._tick):
            if self._blocked:
                self._poke()

    def _on_robot_alive(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            self._robot_left = True
            self._poke()

    def _decode(self, payload: bytes) -> Sensors | None:
        """Sensors of a new state; None for a wake-up or a repeat (lockstep republishes unanswered states)."""
        if not payload:
            return None
        received_ns = time.monotonic_ns()
        msg = p.decode_state(self.layout, payload)
        if msg.seq <= self._last_seq:
            return None
        self._last_seq = msg.seq
        stamps = self._stamps
        stamps[msg.seq] = msg.stamp
        # seqs only grow between start() or a resume and the next (both clear it): the oldest come first
        while (first := next(iter(stamps))) < msg.seq - p.TOUCH_WINDOW:
            del stamps[first]
        c = msg.counters
        extra = {
            "refused": c.refused,
            "refusals": dict(c.reasons),
            "clamped": c.clamped,
            "watchdog_holds": c.watchdog_holds,
            "missed_cycles": c.missed_cycles,
            "last_applied_seq": msg.last_applied_seq,
            "round_trip_ns": msg.round_trip_ns,
            "holding": msg.holding,
            "send_ns": msg.send_ns,
            "latency_ns": received_ns - msg.send_ns,
            "skipped": self._skipped,
        }
        return Sensors(q=msg.q, seq=msg.seq, stamp=msg.stamp, extra=extra)

    def _next(self, timeout: float) -> Sensors:
        deadline = time.monotonic() + timeout
        while True:
            self._blocked = True
            try:
                sample = self._states.recv()
            finally:
                self._blocked = False
            sensors = self._decode(sample.payload.to_bytes())
            if sensors is not None:
                return sensors
            if self._robot_left:  # only once the states received before are read: the last one counts
                # A wake-up queued before the last state must not hide it: read what is queued first.
                while (queued := self._states.try_recv()) is not None:
                    if (sensors := self._decode(queued.payload.to_bytes())) is not None:
                        return sensors
                left = f"robot process on {self.keys.prefix} left (its liveliness token is gone)"
                raise InterfaceError(left)
            if time.monotonic() >= deadline:
                raise InterfaceError(f"robot process stopped publishing on {self.keys.state} for {timeout} s")

    def _newest(self, sensors: Sensors) -> Sensors:
        """Skip to the newest queued state: a late controller answers the present, not a backlog."""
        while (sample := self._states.try_recv()) is not None:
            newer = self._decode(sample.payload.to_bytes())
            if newer is not None:
                self._skipped += 1
                newer.extra["skipped"] = self._skipped
                sensors = newer
        return sensors
