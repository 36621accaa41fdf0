"""The robot process: a :class:`SimRobot` behind the Zenoh wire protocol (docs/protocol.md).

Two clocks:

* **lockstep** — publish state k, wait for the command answering k, step, publish state k+1. The
  robot advances only when the controller answers, so a run is deterministic for a given seed and as
  fast as both ends allow. While nobody answers, state k is published again every ``idle_period`` s,
  so it does not matter which end starts first.
* **realtime** — a wall-clock cycle of ``control_dt``; the latest valid command wins; a cycle without
  a new one repeats the last (as Pepper's DCM does), and after ``watchdog_cycles`` such cycles the
  watchdog declares a hold (state flag, counter) until a valid command arrives.

Holding always means keeping the last applied command as the reference, or the reset posture before
the first one; re-targeting to the measured position instead would let gravity sag accumulate.

Both go through the same safety layer: commands that are malformed, non-finite, of the wrong length,
protocol version or joint order are refused (never applied) and counted; commands outside the joint
limits are clamped and counted. The counters travel in every state message.

Run it with ``taskqp sim ROBOT`` (or ``python -m taskqp.sim.process ROBOT``).
"""

from __future__ import annotations

import contextlib
import queue
import signal
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass
from types import FrameType
from typing import Any, Literal, Protocol

import numpy as np
import zenoh

from taskqp import protocol as p
from taskqp.sim.robot import SimRobot

Clock = Literal["lockstep", "realtime"]

_SPIN_S = 0.0005  # realtime: sleep until this close to the tick, then spin (sleep overshoots ~80-300 µs)


class FrameSink(Protocol):
    """What the process needs of a video recorder (:class:`taskqp.sim.video.Recorder`): ``capture`` is
    called once per cycle and keeps the frames it wants."""

    def capture(self) -> None: ...

    def close(self) -> None: ...


@dataclass
class ProcessOptions:
    clock: Clock = "lockstep"
    max_cycles: int | None = None  # stop after this many control cycles
    duration: float | None = None  # s of robot time; stop when reached
    idle_period: float = 0.1  # s, lockstep: republish the unanswered state this often


class _CommandGate:
    """The safety layer: decides what reaches the robot, and counts what it refused or changed."""

    def __init__(self, layout: p.JointLayout, lower: np.ndarray, upper: np.ndarray) -> None:
        self.layout = layout
        self.lower = lower
        self.upper = upper
        self.counters = p.SafetyCounters()

    def admit(self, payload: bytes) -> tuple[int | None, np.ndarray | None, str | None]:
        """(seq answered or None if unreadable, clamped q or None if refused, reason if refused)."""
        try:
            msg = p.decode_command(self.layout, payload)
        except p.ProtocolError as exc:
            self.counters.refused += 1
            return exc.seq, None, str(exc)
        if not (np.isfinite(msg.q).all() and np.isfinite(msg.qdot).all() and np.isfinite(msg.tau).all()):
            self.counters.refused += 1
            return msg.seq, None, f"command {msg.seq} has non-finite values"
        q = np.clip(msg.q, self.lower, self.upper)
        if not np.array_equal(q, msg.q):
            self.counters.clamped += 1
        return msg.seq, q, None


class RobotProcess:
    """Serves one :class:`SimRobot` on ``taskqp/<name>/...`` over an open Zenoh session."""

    def __init__(
        self,
        robot: SimRobot,
        name: str,
        session: zenoh.Session,
        options: ProcessOptions | None = None,
        recorder: FrameSink | None = None,
        log: bool = True,
        initial_q: np.ndarray | None = None,
    ) -> None:
        """``initial_q``: the reference the robot was reset to (held until the first command)."""
        self.robot = robot
        self.options = options or ProcessOptions()
        self.keys = p.Keys(name)
        self.layout = p.JointLayout(robot.joint_names)
        bodies = robot.sim_model.link_bodies
        self.links = p.JointLayout(sorted(bodies, key=bodies.__getitem__))
        self.gate = _CommandGate(self.layout, robot.sim_model.lower, robot.sim_model.upper)
        self.info = p.Info(
            robot=name,
            joints=list(robot.joint_names),
            control_dt=robot.control_dt,
            clock=self.options.clock,
            links=list(self.links.names),
            physics_dt=robot.physics_dt,
            watchdog_cycles=robot.config.watchdog_cycles,
        )
        self._session = session
        self._recorder = recorder
        self._log = log
        self._stop = threading.Event()
        self._finished = threading.Event()
        self._touches: queue.SimpleQueue[p.TouchMsg] = queue.SimpleQueue()
        self._arrivals: queue.SimpleQueue[tuple[int, bytes]] = queue.SimpleQueue()  # realtime commands
        self._sent_ns: deque[tuple[int, int]] = deque(maxlen=8)  # (seq, send ns) of recent states
        self._last_applied = -1
        self._round_trip = -1
        self._holding = False
        self._hold_q = np.array(initial_q, dtype=float) if initial_q is not None else robot.encoders()
        self._published = 0  # cycle of the newest state published
        self._declared: list[
            zenoh.Publisher | zenoh.Subscriber | zenoh.Queryable | zenoh.LivelinessToken
        ] = []

    # -- lifecycle -----------------------------------------------------------------------------------
    def stop(self) -> None:
        """Ask the loop to finish (thread- and signal-safe)."""
        self._stop.set()

    def run(self) -> int:
        """Serve until stopped or a cycle/duration limit is reached; returns the number of cycles run."""
        self._declare()
        try:
            self._say(
                f"robot {self.keys.robot!r}: {self.layout.n} joints, {self.robot.control_dt * 1e3:g} ms "
                f"{self.options.clock} on {self.keys.prefix}/**"
            )
            if self.options.clock == "lockstep":
                self._run_lockstep()
            else:
                self._run_realtime()
        finally:
            self._undeclare()
        c = self.gate.counters
        self._say(
            f"stopped after {self._published} cycles ({self._published * self.robot.control_dt:.2f} s robot "
            f"time); refused {c.refused}, clamped {c.clamped}, watchdog holds {c.watchdog_holds}"
        )
        return self._published

    def _declare(self) -> None:
        s, k = self._session, self.keys
        if self.options.clock == "lockstep":
            # A Rust FIFO channel read by a blocking recv(), not a Python callback: one thread hop less
            # on the critical path (the arrival time is when recv returns).
            self._command_channel = s.declare_subscriber(k.command)
            command_sub: zenoh.Subscriber[Any] = self._command_channel
        else:
            # Realtime reads commands at the next tick: a callback stamps their arrival for the round trip.
            command_sub = s.declare_subscriber(k.command, self._on_command)
        self._state_pub = s.declare_publisher(
            k.state, express=True, congestion_control=zenoh.CongestionControl.DROP
        )
        self._truth_pub = s.declare_publisher(
            k.truth, express=True, congestion_control=zenoh.CongestionControl.DROP
        )
        self._declared += [
            self._state_pub,
            self._truth_pub,
            command_sub,
            s.declare_subscriber(k.touch, self._on_touch),
            s.declare_queryable(k.info, self._on_info),
            s.liveliness().declare_subscriber(k.alive_controller, self._on_controller, history=True),
            s.liveliness().declare_token(k.alive_robot),
        ]

    def _undeclare(self) -> None:
        for entity in reversed(self._declared):  # the liveliness token first: controllers learn we left
            with contextlib.suppress(zenoh.ZError):  # the session is already closed
                entity.undeclare()
        self._declared.clear()
        if self._recorder is not None:
            self._recorder.close()

    def _done(self) -> bool:
        o = self.options
        return (
            self._stop.is_set()
            or (o.max_cycles is not None and self.robot.cycle >= o.max_cycles)
            or (o.duration is not None and self.robot.time >= o.duration - 1e-9)
        )

    # -- zenoh callbacks (zenoh threads; they only hand over to the loop) -------------------------------
    def _on_command(self, sample: zenoh.Sample) -> None:
        self._arrivals.put((time.monotonic_ns(), sample.payload.to_bytes()))

    def _on_touch(self, sample: zenoh.Sample) -> None:
        try:
            touch = p.decode_touch(sample.payload.to_bytes())
        except p.ProtocolError as exc:
            self._say(f"touch refused: {exc}")
            return
        if touch.link not in self.links.names:
            self._say(f"touch refused: unknown link {touch.link!r}")
            return
        self._touches.put(touch)

    def _on_info(self, query: zenoh.Query) -> None:
        query.reply(self.keys.info, self.info.to_json())

    def _on_controller(self, sample: zenoh.Sample) -> None:
        verb = "connected" if sample.kind == zenoh.SampleKind.PUT else "left"
        self._say(f"controller {verb}")

    # -- the loop ------------------------------------------------------------------------------------
    def _publish(self) -> None:
        r = self.robot
        now = time.monotonic_ns()
        state = p.StateMsg(
            r.cycle,
            r.time,
            r.encoders(),
            self.gate.counters,
            self._last_applied,
            self._round_trip,
            self._holding,
            self.options.clock == "lockstep",
            now,
        )
        self._published = r.cycle  # the newest state sent (lockstep may have simulated one cycle more)
        self._last_state = p.encode_state(self.layout, state)
        self._state_pub.put(self._last_state)
        self._sent_ns.append((r.cycle, now))
        self._last_truth = None
        if not _matching(self._truth_pub):
            return  # nobody listens: spare the ~40 µs of contact forces
        t = r.truth()
        truth = p.TruthMsg(t.cycle, t.time, t.q, t.motor_q, t.qdot, t.tau, t.external, t.contacts, now)
        self._last_truth = p.encode_truth(self.layout, self.links, truth)
        self._truth_pub.put(self._last_truth)

    def _republish(self) -> None:
        """The state still awaiting its answer, again (and its truth), for a controller joining late."""
        self._state_pub.put(self._last_state)
        if self._last_truth is not None:
            self._truth_pub.put(self._last_truth)
        elif _matching(self._truth_pub) and self.robot.cycle == self._published:
            t = self.robot.truth()  # a truth listener arrived since that state was first sent
            msg = p.TruthMsg(t.cycle, t.time, t.q, t.motor_q, t.qdot, t.tau, t.external, t.contacts, 0)
            self._last_truth = p.encode_truth(self.layout, self.links, msg)
            self._truth_pub.put(self._last_truth)

    def _step(self, q: np.ndarray) -> None:
        self.robot.command(q)
        self._advance()

    def _advance(self) -> None:
        while True:
            try:
                touch = self._touches.get_nowait()
            except queue.Empty:
                break
            self.robot.apply_touch(touch.link, touch.point, touch.force, touch.duration, touch.ramp)
        self.robot.advance()
        if self._recorder is not None:
            try:
                self._recorder.capture()
            except Exception as exc:  # a broken video (encoder gone, disk full) must not stop the robot
                self._say(
                    f"recording stopped: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                )
                with contextlib.suppress(Exception):
                    self._recorder.close()
                self._recorder = None

    def _admit(self, received_ns: int, payload: bytes) -> tuple[int | None, np.ndarray | None]:
        seq, q, reason = self.gate.admit(payload)
        refused = self.gate.counters.refused
        if reason is not None and (refused <= 3 or refused % 1000 == 0):  # a broken controller must not flood
            self._say(f"command refused ({refused} so far): {reason}")
        elif seq is not None:
            sent = next((ns for s, ns in self._sent_ns if s == seq), None)
            self._round_trip = received_ns - sent if sent is not None else -1
        return seq, q

    def _wake(self) -> None:
        """Thread: an empty local sample on the command key every idle period, so that the blocking
        ``recv`` of the lockstep loop returns to republish, and to notice a stop request."""
        while not self._finished.wait(self.options.idle_period):
            self._session.put(self.keys.command, b"", allowed_destination=zenoh.Locality.SESSION_LOCAL)

    def _run_lockstep(self) -> None:
        idle = self.options.idle_period
        waker = threading.Thread(target=self._wake, name="taskqp-sim-wake", daemon=True)
        waker.start()
        try:
            self._lockstep_loop(idle)
        finally:
            self._finished.set()
            waker.join()

    def _lockstep_loop(self, idle: float) -> None:
        """Publish state k, wait for the command answering k, publish state k+1, ...

        With a command latency of one cycle or more, cycle k's physics does not use the answer to
        state k, so it runs while the controller computes that answer; state k+1 is still published
        only once the answer has arrived. Same results as stepping after the answer, less waiting.
        """
        robot = self.robot
        pipelined = not robot.next_cycle_needs_answer
        self._publish()
        awaiting = robot.cycle  # the state whose answer we wait for
        last_publish = time.monotonic()
        advanced = False
        while not self._done():
            # Not before the first answer: until then state 0 (and its truth) may have to be sent again.
            if pipelined and not advanced and awaiting > 0:
                self._advance()
                advanced = True
            payload = self._command_channel.recv().payload.to_bytes()
            received_ns = time.monotonic_ns()
            if not payload:  # the waker: nobody answered (yet), say it again for a controller joining late
                if time.monotonic() - last_publish >= idle:
                    self._republish()
                    last_publish = time.monotonic()
                continue
            seq, q = self._admit(received_ns, payload)
            if seq != awaiting:
                continue  # stale or unreadable: still waiting for the answer to this cycle
            # A refused answer still ends the wait (the controller waits for the next state); hold instead.
            if q is not None:
                self._last_applied = seq
                self._hold_q = q
            self._holding = q is None
            if pipelined and advanced:
                robot.command(self._hold_q, answers=awaiting)
                advanced = False
            else:
                self._step(self._hold_q)
            self._publish()
            awaiting = robot.cycle
            last_publish = time.monotonic()

    def _run_realtime(self) -> None:
        dt = self.robot.control_dt
        watchdog = self.robot.config.watchdog_cycles
        last_valid_cycle: int | None = None
        command = self._hold_q
        self._publish()
        tick = time.perf_counter() + dt
        while not self._done():
            _sleep_until(tick)
            tick += dt
            if time.perf_counter() > tick:  # a whole cycle lost (machine stalled): restart the schedule
                tick = time.perf_counter() + dt
            newest: np.ndarray | None = None
            while not self._arrivals.empty():
                seq, q = self._admit(*self._arrivals.get_nowait())
                if q is not None and seq is not None and seq > self._last_applied:
                    newest, self._last_applied = q, seq
            if newest is not None:
                command, last_valid_cycle, self._holding = newest, self.robot.cycle, False
            elif last_valid_cycle is not None and self.robot.cycle - last_valid_cycle >= watchdog:
                self._holding = True
                self.gate.counters.watchdog_holds += 1
            self._step(command)
            self._publish()

    def _say(self, text: str) -> None:
        if self._log:
            print(f"taskqp sim: {text}", file=sys.stderr, flush=True)


def _matching(publisher: zenoh.Publisher) -> bool:
    status: object = publisher.matching_status  # a MatchingStatus object, whatever the stub says
    return bool(getattr(status, "matching", status))


def _sleep_until(deadline: float) -> None:
    remaining = deadline - time.perf_counter()
    if remaining > _SPIN_S:
        time.sleep(remaining - _SPIN_S)
    while time.perf_counter() < deadline:
        pass


def install_signal_handlers(process: RobotProcess) -> None:
    """SIGINT and SIGTERM end the loop cleanly (token undeclared, session closed by the caller)."""

    def handler(signum: int, frame: FrameType | None) -> None:
        process.stop()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


if __name__ == "__main__":
    from taskqp.cli import main

    sys.exit(main(["sim", *sys.argv[1:]]))
