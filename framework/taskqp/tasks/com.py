"""``com``: the centre of mass, e = c − c_target in the world frame."""

from __future__ import annotations

import numpy as np

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState
from taskqp.tasks.base import Task, TaskConfig


class CoMConfig(TaskConfig):
    target: tuple[float, float, float] | None = None  # m, world; None: the CoM at start


class CoMTask(Task):
    """3-D; J = ∂c/∂q from pinocchio, J̇q̇ the CoM acceleration at q̈ = 0."""

    Config = CoMConfig

    def __init__(self, config: CoMConfig, robot: RobotModel) -> None:
        self.dim = 3
        super().__init__(config, robot)
        self.target = np.zeros(3) if config.target is None else np.array(config.target)
        self.target_given = config.target is not None

    def hold(self, state: RobotState) -> None:
        self.target[:] = state.com()[0]

    def set_target(self, target: np.ndarray) -> None:
        self.target[:] = target

    def compute(self, state: RobotState) -> None:
        com, jacobian, drift = state.com()
        np.subtract(com, self.target, out=self.error)
        self.jacobian[:] = jacobian
        self.jdot_qdot[:] = drift
