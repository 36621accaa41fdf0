"""``posture``: joint targets by name, e = q − q_target on the targeted joints."""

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

    def hold(self, state: RobotState) -> None:
        self.target[:] = state.q

    def reset(self, state: RobotState) -> None:
        self.target[~self._given] = state.q[~self._given]

    def set_target(self, target: dict[str, float] | np.ndarray) -> None:
        """A full vector (rad, joint order) or a partial mapping by joint name."""
        if isinstance(target, dict):
            for name, value in target.items():
                self.target[self.robot.joint_index(name)] = value
        else:
            self.target[:] = target

    def compute(self, state: RobotState) -> None:
        np.subtract(state.q, self.target, out=self.error)
        self.jacobian[:] = self._identity  # J = I (the last update may have masked it); J̇q̇ = 0
