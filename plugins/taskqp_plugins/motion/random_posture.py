"""``random_posture``: random set-points for chosen joints, as in the paper's second experiment.

Without ``speed`` each set-point is a step of the posture target (the task's own response shapes the
motion). With ``speed`` the plugin drives the posture task along a reference (target, ref_velocity,
ref_acceleration) that reaches each set-point at a randomized peak joint speed, with a profile drawn
from ``profiles`` (a quintic, or a critically damped approach), optionally retargeted mid-motion, and
a pause drawn from ``hold`` at each set-point. ``clearance`` redraws set-points whose straight
joint-space path brings a link the joints move closer than that to one of its self-collision
partners: the real arm lags and sags below q_d, and the self-collision constraint alone would keep it
only at the module's safety distance (its margin applies to every pair, which pins a shoulder whose
bicep always sits a few centimetres from the torso).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import pinocchio as pin
from pydantic import Field

from taskqp.controller import Controller
from taskqp.plugin import Plugin, PluginConfig
from taskqp_plugins.motion.sequence import posture_task

Positive = Annotated[float, Field(gt=0)]
_PATH_POINTS = 8  # configurations checked along a candidate path
_DRAWS = 50  # candidate set-points before giving up on clearance for this one (counted)


class RandomPostureConfig(PluginConfig):
    task: str = "posture"
    joints: list[str] | None = None  # None: every controlled joint
    hold: tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]] = (1.0, 3.0)  # s, min/max
    margin: Annotated[float, Field(ge=0, lt=0.5)] = 0.05  # × joint range kept away from each limit
    seed: int = 0
    speed: tuple[Positive, Positive] | None = None  # rad/s, peak joint speed of a motion, min/max
    profiles: list[Literal["quintic", "damped"]] = Field(default=["quintic", "damped"], min_length=1)
    retarget: Annotated[float, Field(ge=0, le=1)] = 0.0  # probability that a motion is cut by a new set-point
    clearance: Annotated[float, Field(ge=0)] | None = None  # m, along the path; None: not checked


class RandomPosture(Plugin):
    """Every ``hold`` seconds (uniform in the range) draws a new uniform target within the limits."""

    Config = RandomPostureConfig

    def __init__(self, config: RandomPostureConfig, controller: Controller) -> None:
        super().__init__(config, controller)
        self.cfg = config
        self.task = posture_task(controller, config.task)
        robot = controller.robot
        self.robot = robot
        names = config.joints if config.joints is not None else robot.joint_names
        self.indices = np.array(
            [robot.joint_index(j, loc=("joints", i)) for i, j in enumerate(names)], dtype=int
        )
        span = robot.limits.upper - robot.limits.lower
        self._low = (robot.limits.lower + config.margin * span)[self.indices]
        self._high = (robot.limits.upper - config.margin * span)[self.indices]
        self.dt = controller.dt
        if config.clearance is not None:
            self._init_clearance()
        self.reset(controller)

    def _init_clearance(self) -> None:
        """The self-collision pairs whose distance the chosen joints change."""
        robot = self.robot
        model, geom = robot.model, robot.geometry_model
        moved = {robot.model.joints[robot.model.getJointId(robot.joint_names[i])].idx_v for i in self.indices}
        pairs = geom.collisionPairs

        def moves(geometry: int) -> bool:
            joint = geom.geometryObjects[geometry].parentJoint
            return any(model.joints[k].idx_v in moved for k in model.supports[joint][1:])

        self._pairs = [
            p.geometry_pair_index
            for p in robot.collision_pairs
            if moves(pairs[p.geometry_pair_index].first) or moves(pairs[p.geometry_pair_index].second)
        ]
        self._data = model.createData()
        self._gdata = pin.GeometryData(geom)

    def reset(self, ctrl: Controller) -> None:
        self.rng = np.random.default_rng(self.cfg.seed)
        self._next_change = ctrl.time
        self.changes = 0
        self.retargets = 0
        self.unclear = 0  # set-points short of the clearance (the clearest of _DRAWS tries)
        n = len(self.indices)
        self.ref_q = ctrl.q_d[self.indices].copy()
        self.ref_v = np.zeros(n)
        self.ref_a = np.zeros(n)
        self._profile: str | None = None  # the motion under way; None: pausing at a set-point
        self._cut_at = math.inf  # s, when the motion under way gets a new set-point
        self._paused_at = ctrl.time

    # -- set-points --------------------------------------------------------------------------------
    def _min_distance(self, start: np.ndarray, goal: np.ndarray, ctrl: Controller) -> float:
        q = ctrl.q_d.copy()
        best = math.inf
        for s in np.linspace(0.0, 1.0, _PATH_POINTS):
            q[self.indices] = start + s * (goal - start)
            pin.computeDistances(self.robot.model, self._data, self.robot.geometry_model, self._gdata, q)
            best = min(best, *(self._gdata.distanceResults[i].min_distance for i in self._pairs))
        return best

    def _draw(self, ctrl: Controller) -> np.ndarray:
        """A uniform set-point whose path keeps the clearance; after ``_DRAWS`` tries, the clearest."""
        best, best_distance = None, -math.inf
        for _ in range(_DRAWS):
            goal = self.rng.uniform(self._low, self._high)
            if self.cfg.clearance is None or not self._pairs:
                return goal
            distance = self._min_distance(self.ref_q, goal, ctrl)
            if distance >= self.cfg.clearance:
                return goal
            if distance > best_distance:
                best, best_distance = goal, distance
        self.unclear += 1
        assert best is not None
        return best

    def _start_motion(self, ctrl: Controller) -> None:
        cfg, rng = self.cfg, self.rng
        goal = self._draw(ctrl)
        self.changes += 1
        self._goal = goal
        if cfg.speed is None:  # a step of the target; the task shapes the motion
            self.task.target[self.indices] = goal
            self._next_change = ctrl.time + rng.uniform(*cfg.hold)
            return
        speed = rng.uniform(*cfg.speed)
        distance = max(float(np.max(np.abs(goal - self.ref_q))), 1e-3)
        self._profile = cfg.profiles[int(rng.integers(len(cfg.profiles)))]
        self._t0 = ctrl.time
        if self._profile == "quintic":  # peak speed of a rest-to-rest quintic: 15/8 · distance / T
            self._duration = max(1.875 * distance / speed, 4 * self.dt)
            self._coef = _quintic(self.ref_q, self.ref_v, self.ref_a, goal, self._duration)
            expected = self._duration
        else:  # critically damped: peak speed ω · distance / e from rest
            self._omega = math.e * speed / distance
            expected = 6.0 / self._omega  # ~1.7 % of the distance left
        cut = rng.random() < cfg.retarget
        self._cut_at = ctrl.time + rng.uniform(0.3, 0.8) * expected if cut else math.inf

    # -- per cycle -----------------------------------------------------------------------------------
    def before(self, ctrl: Controller) -> None:
        if self.cfg.speed is None:
            if ctrl.time + 1e-9 >= self._next_change:
                self._start_motion(ctrl)
            return
        t = ctrl.time
        if self._profile is None and ctrl.time + 1e-9 >= self._next_change:
            self._start_motion(ctrl)
        elif self._profile is not None and ctrl.time + 1e-9 >= self._cut_at:
            self.retargets += 1
            self._start_motion(ctrl)
        if self._profile == "quintic":
            s = min(t - self._t0, self._duration)
            self.ref_q, self.ref_v, self.ref_a = _quintic_eval(self._coef, s)
            arrived = t - self._t0 >= self._duration
        elif self._profile == "damped":
            w = self._omega
            self.ref_a = w * w * (self._goal - self.ref_q) - 2.0 * w * self.ref_v
            self.ref_v = self.ref_v + self.ref_a * self.dt
            self.ref_q = self.ref_q + self.ref_v * self.dt
            near = np.abs(self._goal - self.ref_q) < 1e-3
            arrived = bool(np.all(near) and np.all(np.abs(self.ref_v) < 1e-2))
        else:
            arrived = False
        if self._profile is not None and arrived:
            self.ref_q = self._goal.copy()
            self.ref_v = np.zeros_like(self.ref_v)
            self.ref_a = np.zeros_like(self.ref_a)
            self._profile = None
            self._cut_at = math.inf
            self._next_change = ctrl.time + self.rng.uniform(*self.cfg.hold)
            self._paused_at = ctrl.time
        self.task.target[self.indices] = self.ref_q
        self.task.ref_velocity[self.indices] = self.ref_v
        self.task.ref_acceleration[self.indices] = self.ref_a

    def pause_left(self, now: float) -> float | None:
        """s of pause left at the current set-point; None while a motion is under way (or without
        ``speed``, where the task's response is never known to be over)."""
        if self.cfg.speed is None or self._profile is not None:
            return None
        return self._next_change - now

    def paused_for(self, now: float) -> float:
        """s since the reference reached the current set-point."""
        return now - self._paused_at

    def log_values(self) -> dict[str, float]:
        return {
            "changes": float(self.changes),
            "retargets": float(self.retargets),
            "unclear": float(self.unclear),
        }


def _quintic(q0: np.ndarray, v0: np.ndarray, a0: np.ndarray, q1: np.ndarray, T: float) -> np.ndarray:
    """Coefficients (6, n) of the quintic from (q0, v0, a0) to (q1, 0, 0) in T s."""
    d = q1 - q0
    c3 = (20 * d - (12 * v0 + 3 * a0 * T) * T) / (2 * T**3)
    c4 = (-30 * d + (16 * v0 + 3 * a0 * T) * T) / (2 * T**4)
    c5 = (12 * d - (6 * v0 + a0 * T) * T) / (2 * T**5)
    return np.array([q0, v0, a0 / 2, c3, c4, c5])


def _quintic_eval(c: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration of the quintic at s s."""
    powers = s ** np.arange(6)
    q = powers @ c
    v = (np.arange(1, 6) * powers[:5]) @ c[1:]
    a = (np.array([2, 6, 12, 20]) * powers[:4]) @ c[2:]
    return q, v, a
