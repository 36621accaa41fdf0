"""The robot process: a :class:`SimRobot` behind the Zenoh wire protocol (docs/protocol.md).

Two clocks:

* **lockstep** — publish state k, wait for the command answering k, step, publish state k+1. The
  robot advances only when the controller answers, so a run is deterministic for a given seed and as
  fast as both ends allow. While nobody answers, state k is published again every ``idle_period`` s,
  so it does not matter which end starts first.
* **realtime** — a wall-clock cycle of ``control_dt``; the newest accepted command wins; a cycle
  without a new one repeats the last (as Pepper's DCM does), and after ``watchdog_cycles × control_dt``
  s of wall time without one, or as soon as the last controller's liveliness token goes, the robot
  declares a hold (state flag, counter) until a command is accepted again.

Holding always means keeping the last applied command as the reference, or the reset posture before
the first one; re-targeting to the measured position instead would let gravity sag accumulate.

Both go through the same safety layer: :class:`taskqp.protocol.AcceptanceWindow` refuses (never
applies) and counts by reason every command that does not answer a state just published or is not
well formed; commands outside the joint limits are clamped and counted. The counters travel in every
state message.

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


_MAX_QUEUED = 64  # realtime: commands kept between two ticks; more are refused as "overflow"


class _CommandGate:
    """The safety layer: the acceptance rule, then the joint limits; counts what it refused or changed."""

    def __init__(self, layout: p.JointLayout, lower: np.ndarray, upper: np.ndarray, window: int) -> None:
        self.window = p.AcceptanceWindow(layout, window)
        self.counters = self.window.counters
        self.lower = lower
        self.upper = upper

    def admit(self, payload: bytes) -> tuple[p.Admission, np.ndarray | None]:
        """The decision, and the clamped q to apply (None if refused)."""
        admission = self.window.admit(payload)
        if admission.command is None:
            return admission, None
        q = np.clip(admission.command.q, self.lower, self.upper)
        if (q != admission.command.q).any():  # finite values (admit refuses others): array_equal's meaning
            self.counters.clamped += 1
        return admission, q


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
        velocity: np.ndarray | None = None,
    ) -> None:
        """``initial_q``: the reference the robot was reset to (held until the first command);
        ``velocity``: rad/s, the joint velocity limits ``info`` reports (the robot module's; inf if None)."""
        if velocity is None:
            velocity = np.full(len(robot.joint_names), np.inf)
        self.robot = robot
        self.options = options or ProcessOptions()
        self.keys = p.Keys(name)
        self.layout = p.JointLayout(robot.joint_names)
        bodies = robot.sim_model.link_bodies
        self.links = p.JointLayout(sorted(bodies, key=bodies.__getitem__))
        sm = robot.sim_model
        # lockstep: the awaited state is the only one a command may answer
        window = 1 if self.options.clock == "lockstep" else p.COMMAND_WINDOW
        self.gate = _CommandGate(self.layout, sm.lower, sm.upper, window)
        self.info = p.Info(
            robot=name,
            joints=list(robot.joint_names),
            control_dt=robot.control_dt,
            clock=self.options.clock,
            links=list(self.links.names),
            physics_dt=robot.physics_dt,
            watchdog_cycles=robot.config.watchdog_cycles,
            limits=p.InfoLimits(list(sm.lower), list(sm.upper), list(velocity), list(sm.effort)),
            latency_cycles=robot.config.latency_cycles,
            command_window=window,
        )
        self._session = session
        self._recorder = recorder
        self._log = log
        self._stop = threading.Event()
        self._finished = threading.Event()
        self._touches: queue.SimpleQueue[bytes] = queue.SimpleQueue()  # admitted by the loop's thread
        self._arrivals: deque[tuple[int, bytes]] = deque()  # realtime commands: (arrival ns, payload)
        self._overflow = 0  # realtime commands dropped because _MAX_QUEUED were waiting
        self._touch_overflow = 0  # touches dropped for the same reason
        self._drops = threading.Lock()  # the two counts above: written by Zenoh threads, read by the loop
        self._controllers = 0  # liveliness tokens of controllers present
        self._last_applied = -1
        self._round_trip = -1
        self._holding = False
        self._hold_q = np.array(initial_q, dtype=float) if initial_q is not None else robot.encoders()
        self._published = 0  # cycle of the newest state published
        self._last_truth: bytes | None = None  # the truth of that state, if it was computed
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
        if len(self._arrivals) >= _MAX_QUEUED:  # a flood must not grow memory; counted at the next tick
            with self._drops:
                self._overflow += 1
            return
        self._arrivals.append((time.monotonic_ns(), sample.payload.to_bytes()))

    def _on_touch(self, sample: zenoh.Sample) -> None:
        if self._touches.qsize() >= _MAX_QUEUED:  # counted as refused at the next cycle
            with self._drops:
                self._touch_overflow += 1
            return
        self._touches.put(sample.payload.to_bytes())

    def _on_info(self, query: zenoh.Query) -> None:
        query.reply(self.keys.info, self.info.to_json())

    def _on_controller(self, sample: zenoh.Sample) -> None:
        joined = sample.kind == zenoh.SampleKind.PUT
        self._controllers = max(0, self._controllers + (1 if joined else -1))
        self._say(f"controller {'connected' if joined else 'left'}")

    # -- the loop ------------------------------------------------------------------------------------
    def _publish(self) -> None:
        r = self.robot
        lockstep = self.options.clock == "lockstep"
        self._state = p.StateMsg(r.cycle, r.time, r.encoders(), self.gate.counters, lockstep=lockstep)
        self._published = r.cycle  # the newest state sent (lockstep may have simulated one cycle more)
        self._put_state()
        self._last_truth = None
        if not _matching(self._truth_pub):
            return  # nobody listens: spare the ~40 µs of contact forces
        self._put_truth()

    def _put_truth(self) -> None:
        t = self.robot.truth()
        msg = p.TruthMsg(
            t.cycle, t.time, t.q, t.motor_q, t.qdot, t.tau, t.external, t.contacts, 0, t.self_contacts
        )
        self._last_truth = p.encode_truth(self.layout, self.links, msg)
        self._truth_pub.put(self._last_truth)

    def _put_state(self) -> None:
        """Send the current state with the counters as they are now."""
        s = self._state
        s.counters, s.last_applied_seq, s.round_trip_ns = (
            self.gate.counters,
            self._last_applied,
            self._round_trip,
        )
        s.holding, s.send_ns = self._holding, time.monotonic_ns()
        self._state_pub.put(p.encode_state(self.layout, s))
        self.gate.window.published(s.seq, s.stamp, s.send_ns)

    def _republish(self) -> None:
        """The state still awaiting its answer, again (and its truth), for a controller joining late;
        its counters are the current ones."""
        self._take_touches()
        self._put_state()
        if self._last_truth is not None:
            self._truth_pub.put(self._last_truth)
        elif _matching(self._truth_pub) and self.robot.cycle == self._published:
            self._put_truth()  # a truth listener arrived since that state was first sent

    def _step(self, q: np.ndarray) -> None:
        self.robot.command(q)
        self._advance()

    def _take_touches(self) -> None:
        """Admit the touches received (they must answer a published state) and start them now."""
        if self._touch_overflow:  # read without the lock first: this runs every cycle, touches are rare
            with self._drops:
                overflow, self._touch_overflow = self._touch_overflow, 0
            self.gate.counters.touches_refused += overflow
        while not self._touches.empty():  # this thread is the only reader
            payload = self._touches.get_nowait()
            touch = self.gate.window.admit_touch(payload, self.links.names)
            if isinstance(touch, p.ProtocolError):
                self._say(f"touch refused ({self.gate.counters.touches_refused} so far): {touch}")
                continue
            self.robot.apply_touch(touch.link, touch.point, touch.force, touch.duration, touch.ramp)

    def _advance(self) -> None:
        self._take_touches()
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
        """(seq of the published state the command answers, or None; the q to apply, or None)."""
        admission, q = self.gate.admit(payload)
        if admission.reason is not None:
            count = self.gate.counters.reasons[admission.reason]
            if count <= 3 or count % 1000 == 0:  # a broken controller must not flood the log
                self._say(f"command refused ({admission.reason}: {count} so far): {admission.message}")
        elif admission.state_sent_ns is not None:
            self._round_trip = received_ns - admission.state_sent_ns
        return admission.answers, q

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
                self._take_touches()
                if time.monotonic() - last_publish >= idle:
                    self._republish()
                    last_publish = time.monotonic()
                continue
            seq, q = self._admit(received_ns, payload)
            if seq != awaiting:
                continue  # not an answer to this cycle (refused, counted): still waiting for it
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
        watchdog_ns = round(self.robot.config.watchdog_cycles * dt * 1e9)  # wall time, not cycles
        counters = self.gate.counters
        last_valid_ns: int | None = None
        command = self._hold_q
        self._publish()
        start = time.perf_counter()
        tick = 1  # ticks at start + k·dt: the schedule never drifts, whatever a cycle costs
        while not self._done():
            deadline = start + tick * dt
            _sleep_until(deadline)
            behind = int((time.perf_counter() - deadline) / dt)
            if behind > 0:  # whole cycles lost (machine stalled): skip their ticks, count them
                counters.missed_cycles += behind
            tick += 1 + behind
            newest: np.ndarray | None = None
            while self._arrivals:
                seq, q = self._admit(*self._arrivals.popleft())
                if q is not None and seq is not None:
                    newest, self._last_applied = q, seq
            with self._drops:
                overflow, self._overflow = self._overflow, 0
            for _ in range(overflow):
                counters.refuse("overflow")
            now = time.monotonic_ns()
            if newest is not None:
                command, last_valid_ns, self._holding = newest, now, False
            elif last_valid_ns is not None and (now - last_valid_ns >= watchdog_ns or self._controllers == 0):
                self._holding = True
                counters.watchdog_holds += 1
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
