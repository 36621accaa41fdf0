"""The simulated robot in lockstep: one :meth:`SimRobot.step` per control cycle.

Per cycle, as Pepper's DCM does: the joint-angle command is clamped to the joint limits, held back
``latency_cycles`` cycles, then followed by a reference that ramps linearly from the previous one over
the cycle; the motor boards' PD tracks it at the physics rate. The only position feedback is the
quantized, noisy link-side encoder.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from taskqp.errors import ConfigError
from taskqp.robot.module import RobotModule
from taskqp.sim.config import SimConfig
from taskqp.sim.model import SimModel, build_model
from taskqp.sim.scenario import Scenario, Touch
from taskqp.yamlio import validate


@dataclass(frozen=True)
class Truth:
    """What the simulator knows and the controller does not (joint vectors in ``joint_names`` order)."""

    q: np.ndarray  # rad, link angles
    motor_q: np.ndarray  # rad, motor-side angles (link − backlash gap)
    qdot: np.ndarray  # rad/s, link velocities
    tau: np.ndarray  # N·m, motor torques after saturation
    external: dict[str, np.ndarray]  # link -> (force N, torque N·m about the link COM), world; touches
    contacts: dict[str, np.ndarray]  # link -> N, world, sum of the contact forces on the link
    time: float  # s
    cycle: int
    self_contacts: frozenset[str] = frozenset()  # links of ``contacts`` touching another robot link


class SimRobot:
    """A MuJoCo robot that behaves like Pepper's position-controlled hardware."""

    def __init__(
        self, module: RobotModule, config: SimConfig, seed: int = 0, scenario: Scenario | None = None
    ) -> None:
        if scenario is not None and scenario.obstacles:  # the scene of the scenario joins the config's
            config = config.model_copy(update={"obstacles": [*config.obstacles, *scenario.obstacles]})
        self.config = config
        self.sim_model: SimModel = build_model(module, config)
        self.mj_model: mujoco.MjModel = self.sim_model.model
        self.mj_data = mujoco.MjData(self.mj_model)
        self.joint_names: list[str] = list(self.sim_model.joint_names)
        self.control_dt: float = config.control_dt
        self.physics_dt: float = config.physics_dt
        self.cycle: int = 0
        self._nstep = config.substeps
        self._kd_over_kp = np.array(
            [config.actuators.for_joint(n).kd / config.actuators.for_joint(n).kp for n in self.joint_names]
        )
        self._resolution = config.encoder.resolution
        self._noise_std = config.encoder.noise_std
        self._rng = np.random.default_rng(seed)
        self._scenario = scenario
        if scenario is not None:
            scenario.check_links(list(self.sim_model.link_bodies))
        self.default_q: np.ndarray = np.clip(  # rad, the module's default posture within the limits
            [module.default_posture.get(n, 0.0) for n in self.joint_names],
            self.sim_model.lower,
            self.sim_model.upper,
        )
        self._link_names = {i: n for n, i in self.sim_model.link_bodies.items()}  # body id -> link
        self._touches: list[Touch] = []
        self._anchors: dict[int, np.ndarray] = {}  # m, world: where each pressing hand started
        self._pending: deque[tuple[int, np.ndarray]] = deque()  # (cycle answered, command)
        self._ref = self.default_q.copy()
        self._encoders = self.default_q.copy()
        self.reset()

    @property
    def time(self) -> float:
        """s of simulated time since reset."""
        return float(self.mj_data.time)

    def reset(self, q: np.ndarray | None = None) -> None:
        """Put the robot at ``q`` (default posture if None), settled under gravity, at time 0."""
        m, d, sm = self.mj_model, self.mj_data, self.sim_model
        q0 = self.default_q if q is None else np.clip(np.asarray(q, dtype=float), sm.lower, sm.upper)
        mujoco.mj_resetData(m, d)
        d.qpos[sm.motor_qpos] = q0
        self._ref = q0.copy()
        self._pending.clear()
        self._touches = list(self._scenario.touches) if self._scenario is not None else []
        self._anchors = {}
        self._set_reference_ramp(np.zeros_like(q0))
        mujoco.mj_forward(m, d)
        settle = round(self.config.settle_time / self.physics_dt)
        if settle:
            mujoco.mj_step(m, d, settle)
            self._set_reference_ramp(np.zeros_like(q0))
        d.time = 0.0
        self.cycle = 0
        self._sample_encoders()

    def step(self, q_command: np.ndarray) -> None:
        """One control cycle with the command ``q_command`` (rad, ``joint_names`` order)."""
        self.command(q_command)
        self.advance()

    def command(self, q_command: np.ndarray, answers: int | None = None) -> None:
        """Queue the answer to the state of cycle ``answers`` (default: the current one); it is used
        during cycle ``answers + latency_cycles``."""
        sm = self.sim_model
        cycle = self.cycle if answers is None else answers
        self._pending.append((cycle, np.clip(np.asarray(q_command, dtype=float), sm.lower, sm.upper)))

    @property
    def next_cycle_needs_answer(self) -> bool:
        """Whether :meth:`advance` needs the answer to the current state (only with no latency)."""
        return self.config.latency_cycles == 0

    def advance(self) -> None:
        """One control cycle of physics with the command due now, the one answering the state of
        ``latency_cycles`` cycles ago (the reference held when there is none yet)."""
        due = self.cycle - self.config.latency_cycles
        target = self._ref
        while self._pending and self._pending[0][0] <= due:
            target = self._pending.popleft()[1]
        self._set_reference_ramp((target - self._ref) / self.control_dt)
        if self._touches or self.mj_data.xfrc_applied.any():  # and once after the last, to clear it
            self._apply_touches(self.time + 0.5 * self.control_dt)
        mujoco.mj_step(self.mj_model, self.mj_data, self._nstep)
        self._ref = target
        self.cycle += 1
        self._sample_encoders()

    def encoders(self) -> np.ndarray:
        """rad, link-side angles as Pepper's encoders report them (sampled at the end of the cycle)."""
        return self._encoders.copy()

    def truth(self) -> Truth:
        d, sm = self.mj_data, self.sim_model
        names = self._link_names
        pushed = np.flatnonzero(d.xfrc_applied.any(axis=1))
        external = {names[b]: d.xfrc_applied[b].copy() for b in pushed.tolist() if b in names}
        contacts, self_contacts = self._contact_forces()
        return Truth(
            q=sm.link_q(d.qpos),
            motor_q=d.qpos[sm.motor_qpos].copy(),
            qdot=sm.link_qdot(d.qvel),
            tau=d.actuator_force[: len(self.joint_names)].copy(),
            external=external,
            contacts=contacts,
            time=self.time,
            cycle=self.cycle,
            self_contacts=frozenset(self_contacts),
        )

    def apply_touch(
        self, link: str, point: np.ndarray, force: np.ndarray, duration: float, ramp: float = 0.02
    ) -> None:
        """Start a touch now: ``force`` (N, world) at ``point`` (m, link frame) for ``duration`` s."""
        if link not in self.sim_model.link_bodies:
            raise ConfigError(f"unknown link {link!r}")
        touch = {"link": link, "point": list(point), "force": list(force), "onset": self.time}
        self._touches.append(validate(Touch, touch | {"duration": duration, "ramp": ramp}, prefix=("touch",)))

    def _set_reference_ramp(self, rate: np.ndarray) -> None:
        """Start the cycle's reference at the previous one, ramping at ``rate`` (rad/s).

        The activation carries an offset (kd/kp)·rate so that kp·(act − q) − kd·q̇ equals
        kp·(ref − q) + kd·(rate − q̇): a PD on the tracking error and its rate.
        """
        d, sm = self.mj_data, self.sim_model
        d.act[sm.actuator_act] = self._ref + self._kd_over_kp * rate
        d.ctrl[: len(rate)] = rate

    def _apply_touches(self, t: float) -> None:
        """Set ``xfrc_applied`` for the cycle from the touches active at ``t`` (held over the cycle)."""
        m, d = self.mj_model, self.mj_data
        d.xfrc_applied[:] = 0.0
        bodies = self.sim_model.link_bodies
        for touch in self._touches:
            body = bodies[touch.link]
            if touch.stiffness is not None and t >= touch.onset and id(touch) not in self._anchors:
                self._anchors[id(touch)] = touch.point_in_world(d, body)  # where a hand starts pressing
            d.xfrc_applied[body] += touch.wrench(m, d, body, t, self._anchors.get(id(touch)))
        self._touches = [touch for touch in self._touches if touch.end > t]
        self._anchors = {
            id(touch): self._anchors[id(touch)] for touch in self._touches if id(touch) in self._anchors
        }

    def _contact_forces(self) -> tuple[dict[str, np.ndarray], set[str]]:
        """Per link, the summed contact force (N, world); and the links in contact with the robot itself."""
        m, d, names = self.mj_model, self.mj_data, self._link_names
        out: dict[str, np.ndarray] = {}
        self_contacts: set[str] = set()
        wrench = np.zeros(6)
        for i in range(d.ncon):
            contact = d.contact[i]
            mujoco.mj_contactForce(m, d, i, wrench)
            on_geom2 = contact.frame.reshape(3, 3).T @ wrench[:3]  # the force geom1 exerts on geom2
            bodies = [int(m.geom_bodyid[contact.geom2]), int(m.geom_bodyid[contact.geom1])]
            both = all(body in names for body in bodies)
            for body, sign in zip(bodies, (1.0, -1.0), strict=True):
                if body in names:
                    name = names[body]
                    out[name] = out.get(name, np.zeros(3)) + sign * on_geom2
                    if both:
                        self_contacts.add(name)
        return out, self_contacts

    def _sample_encoders(self) -> None:
        q = self.sim_model.link_q(self.mj_data.qpos)
        if self._noise_std > 0:
            q += self._rng.normal(0.0, self._noise_std, q.shape)
        self._encoders = np.round(q / self._resolution) * self._resolution
