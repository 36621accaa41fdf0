"""``posture``: joint targets by name, e = q − q_target on the targeted joints.

Who owns the target: motion generators (``random_posture``, ``posture_sequence``, a user's plugin) write
the *reference* (``target``, ``set_target``); a reactive plugin (``compliance``) *overrides* single
joints (``override``) until it ``release``s them. While a joint is overridden the task tracks the
override and the reference keeps whatever the generator writes, so the order of the plugins in the
YAML does not matter and the generator's motion resumes where it is once the joint is released. The
generator's feed-forward (``ref_velocity``, ``ref_acceleration``) is weighed like its reference.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState
from taskqp.tasks.base import Task, TaskConfig


class PostureConfig(TaskConfig):
    target: dict[str, float] = Field(default_factory=dict)  # rad; joints not named hold their value at start


class PostureTask(Task):
    """All controlled joints (dim = nv); partial targets leave the other joints at their start value."""

    Config = PostureConfig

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
        self.overridden = np.zeros(robot.nv, dtype=bool)  # joints whose reference is overridden
        self._override = np.zeros(robot.nv)  # rad, where overridden
        self._share = np.ones(robot.nv)  # of the override in the tracked target, where overridden

    def hold(self, state: RobotState) -> None:
        self.target[:] = state.q
        self.overridden[:] = False

    def reset(self, state: RobotState) -> None:
        self.target[~self._given] = state.q[~self._given]
        self.overridden[:] = False

    def override(self, indices: np.ndarray, values: np.ndarray, share: np.ndarray | float = 1.0) -> None:
        """Track share · values + (1 − share) · reference (rad) on the joints ``indices``, until released.

        The mix is taken when the task is computed, so it follows a reference written after this call.
        """
        self._override[indices] = values
        self._share[indices] = share
        self.overridden[indices] = True

    def release(self, indices: np.ndarray) -> None:
        """Track the reference again on the joints ``indices``."""
        self.overridden[indices] = False

    def tracked(self) -> np.ndarray:
        """The target the task tracks now: the override where set, the reference elsewhere (rad)."""
        mixed = self._share * self._override + (1.0 - self._share) * self.target
        return np.where(self.overridden, mixed, self.target)

    def set_target(self, target: dict[str, float] | np.ndarray) -> None:
        """Write the reference: a full vector (rad, joint order) or a partial mapping by joint name."""
        if isinstance(target, dict):
            for name, value in target.items():
                self.target[self.robot.joint_index(name)] = value
        else:
            self.target[:] = target

    def update(self, state: RobotState) -> None:
        """:meth:`Task.update`, with a generator's feed-forward (``ref_velocity``, ``ref_acceleration``)
        weighed like its reference on overridden joints: an overridden joint does not keep its speed."""
        if not self.overridden.any():
            super().update(state)
            return
        v, a = self.ref_velocity.copy(), self.ref_acceleration.copy()
        keep = np.where(self.overridden, 1.0 - self._share, 1.0)
        self.ref_velocity *= keep
        self.ref_acceleration *= keep
        try:
            super().update(state)
        finally:  # the generator's own values, for it to read or keep
            self.ref_velocity[:] = v
            self.ref_acceleration[:] = a

    def compute(self, state: RobotState) -> None:
        np.subtract(state.q, self.target, out=self.error)
        if self.overridden.any():
            self.error[:] = state.q - self.tracked()
        self.jacobian[:] = self._identity  # J = I (the last update may have masked it); J̇q̇ = 0
