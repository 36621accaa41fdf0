"""``posture``: joint targets by name, e = q − q_target on the targeted joints.

Who owns the target: motion generators (``random_posture``, ``posture_sequence``, a user's plugin) write
the *reference* (``target``, ``set_target``); a reactive plugin (``compliance``) *overrides* single
joints (``override``) until it ``release``s them. While a joint is overridden the task tracks the
override and the reference keeps whatever the generator writes, so the order of the plugins in the
YAML does not matter and the generator's motion resumes where it is once the joint is released. The
generator's feed-forward (``ref_velocity``, ``ref_acceleration``) is weighed like its reference.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numba
import numpy as np
from pydantic import Field

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState
from taskqp.tasks.base import Task, TaskConfig


@numba.njit("void(f8[:], b1[:], f8[:], f8[:], f8[:])", cache=True)
def _tracked(
    target: np.ndarray, overridden: np.ndarray, override: np.ndarray, share: np.ndarray, out: np.ndarray
) -> None:
    """The target tracked (rad): share · override + (1 − share) · reference where overridden, else the
    reference (compiled: five numpy calls otherwise)."""
    for i in range(target.shape[0]):
        if overridden[i]:
            out[i] = share[i] * override[i] + (1.0 - share[i]) * target[i]
        else:
            out[i] = target[i]


@numba.njit("void(f8[:], f8[:], b1[:], f8[:], f8[:], f8[:], f8[:])", cache=True)
def _error(
    q: np.ndarray,
    target: np.ndarray,
    overridden: np.ndarray,
    override: np.ndarray,
    share: np.ndarray,
    tracked: np.ndarray,
    error: np.ndarray,
) -> None:
    """e = q − the target tracked (:func:`_tracked`, into ``tracked``), into ``error`` (rad)."""
    _tracked(target, overridden, override, share, tracked)
    for i in range(q.shape[0]):
        error[i] = q[i] - tracked[i]


@numba.njit(
    "void(f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], f8[:], b1[:], f8[:], f8[:], f8, f8, f8[:], f8[:], "
    "f8[:], f8[:])",
    cache=True,
)
def _rows(
    q: np.ndarray,
    target: np.ndarray,
    override: np.ndarray,
    tracked: np.ndarray,
    error: np.ndarray,
    v: np.ndarray,
    ref_velocity: np.ndarray,
    ref_acceleration: np.ndarray,
    overridden: np.ndarray,
    share: np.ndarray,
    override_stiffness: np.ndarray,
    stiffness: float,
    damping: float,
    scale: np.ndarray,
    error_velocity: np.ndarray,
    desired: np.ndarray,
    b: np.ndarray,
) -> None:
    """Task.update's law for J = I, J̇q̇ = 0, one joint at a time (compiled: the same with numpy is ~10
    small-array calls): ė = q̇ − v_ref (all joints, as Task.update), a* = −K e − D ė + a_ref, b = scale a*.
    The generator's feed-forward weighs like its reference: an overridden joint keeps (1 − share) of it;
    an override with its own gain k (≥ 0, damped by 2√k) weighs it with the task's by the same share.
    e is computed first, by :func:`_error`."""
    _error(q, target, overridden, override, share, tracked, error)
    for i in range(error.shape[0]):
        k, d, keep = stiffness, damping, 1.0
        if overridden[i]:
            keep = 1.0 - share[i]
            if override_stiffness[i] >= 0.0:  # its gains weigh like its target: no jump at release
                k = share[i] * override_stiffness[i] + keep * stiffness
                d = share[i] * 2.0 * math.sqrt(override_stiffness[i]) + keep * damping
        error_velocity[i] = v[i] - ref_velocity[i] * keep
        desired[i] = -k * error[i] - d * error_velocity[i] + ref_acceleration[i] * keep
        b[i] = scale[i] * desired[i]


class PostureConfig(TaskConfig):
    target: dict[str, float] = Field(default_factory=dict)  # rad; joints not named hold their value at start


class PostureTask(Task):
    """All controlled joints (dim = nv); partial targets leave the other joints at their start value."""

    Config = PostureConfig
    constant_rows: ClassVar[bool] = True  # A changes only with rows_version (see TaskQP)

    def __init__(self, config: PostureConfig, robot: RobotModel) -> None:
        self.dim = robot.nv
        super().__init__(config, robot)
        self.target = robot.default_q.copy()
        self._given = np.zeros(robot.nv, dtype=bool)
        for name, value in config.target.items():
            i = robot.joint_index(name, loc=("target", name))
            self.target[i] = value
            self._given[i] = True
        self._identity = np.eye(robot.nv)
        self.jacobian[:] = self._identity
        self.overridden = np.zeros(robot.nv, dtype=bool)  # joints whose reference is overridden
        self._override = np.zeros(robot.nv)  # rad, where overridden
        self._share = np.ones(robot.nv)  # of the override in the tracked target, where overridden
        self._override_stiffness = np.full(robot.nv, -1.0)  # 1/s², where overridden; < 0: the task's
        self._target_now = np.zeros(robot.nv)  # rad, what compute() tracked
        # A = diag(√w · dim_weight) on the selected joints is constant: written again only when the
        # weight changes (see update).
        self._selected = np.ones(robot.nv) if self.selection is None else self.selection.astype(float)
        self._rows_of: tuple[int, float] | None = None  # (id of the A written, weight), for update
        self.rows_version = 0  # counts the writes of A, for TaskQP's kept block of H

    def hold(self, state: RobotState) -> None:
        self.target[:] = state.q
        self.overridden[:] = False

    def reset(self, state: RobotState) -> None:
        self.target[~self._given] = state.q[~self._given]
        self.overridden[:] = False

    def override(
        self,
        indices: np.ndarray,
        values: np.ndarray,
        share: np.ndarray | float = 1.0,
        stiffness: float | None = None,
    ) -> None:
        """Track share · values + (1 − share) · reference (rad) on the joints ``indices``, until released;
        with ``stiffness`` (1/s², critically damped) in place of the task's on those joints, mixed with
        the task's by ``share`` as the target is.

        The mix is taken when the task is computed, so it follows a reference written after this call.
        """
        self._override[indices] = values
        self._share[indices] = share
        self._override_stiffness[indices] = -1.0 if stiffness is None else stiffness
        self.overridden[indices] = True

    def release(self, indices: np.ndarray) -> None:
        """Track the reference again on the joints ``indices``."""
        self.overridden[indices] = False

    def tracked(self) -> np.ndarray:
        """The target the task tracks now: the override where set, the reference elsewhere (rad)."""
        out = np.empty_like(self.target)
        _tracked(self.target, self.overridden, self._override, self._share, out)
        return out

    def set_target(self, target: dict[str, float] | np.ndarray) -> None:
        """Write the reference: a full vector (rad, joint order) or a partial mapping by joint name."""
        if isinstance(target, dict):
            for name, value in target.items():
                self.target[self.robot.joint_index(name)] = value
        else:
            self.target[:] = target

    def compute(self, state: RobotState) -> None:
        _error(
            state.q, self.target, self.overridden, self._override, self._share, self._target_now, self.error
        )
        if self._unselected is not None:  # J = I (set at start; J̇q̇ = 0), where the last update masked it
            self.jacobian[:] = self._identity

    def update(self, state: RobotState) -> None:
        """:meth:`Task.update` for J = I: one compiled loop, and A rewritten only when needed; the
        generator's ``ref_velocity``/``ref_acceleration`` are left as it wrote them."""
        if self._unselected is not None:  # as Task.update leaves J: rows on the selected joints only
            self.jacobian[:] = self._identity
            self.jacobian[:, self._unselected] = 0.0
        if self._rows_of != (id(self.A), self.weight):  # a new weight, or the solver gave new buffers
            self._scale = math.sqrt(self.weight) * self.dim_weight
            self.A[:] = np.diag(self._scale * self._selected)
            self._rows_of = (id(self.A), self.weight)
            self.rows_version += 1
        _rows(  # e as compute() gives it, then the rows
            state.q,
            self.target,
            self._override,
            self._target_now,
            self.error,
            state.v,
            self.ref_velocity,
            self.ref_acceleration,
            self.overridden,
            self._share,
            self._override_stiffness,
            self.stiffness,
            self.damping,
            self._scale,
            self.error_velocity,
            self.desired_acceleration,
            self.b,
        )
