"""``position``: a frame's origin, e = p − p_target in the world frame."""

from __future__ import annotations

import numpy as np

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LWA, RobotState
from taskqp.tasks.frame import FrameTask, PositionTargetConfig


class PositionTask(FrameTask):
    """3-D; J is the linear part of the LOCAL_WORLD_ALIGNED frame Jacobian, J̇q̇ the classical drift."""

    Config = PositionTargetConfig

    def __init__(self, config: PositionTargetConfig, robot: RobotModel) -> None:
        self.dim = 3
        super().__init__(config, robot)

    def compute(self, state: RobotState) -> None:
        np.subtract(state.frame_placement(self.frame_id).translation, self.target.translation, out=self.error)
        self.jacobian[:] = state.frame_jacobian(self.frame_id, LWA)[:3]
        self.jdot_qdot[:] = state.frame_drift(self.frame_id, LWA)[:3]
