"""``orientation``: a frame's rotation, e = log₃(R_targetᵀ R) in the frame (body) axes."""

from __future__ import annotations

import pinocchio as pin

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks.frame import FrameTask, OrientationTargetConfig


class OrientationTask(FrameTask):
    """3-D; velocity is the body angular velocity ω = J q̇ (J: angular rows of the LOCAL Jacobian)."""

    Config = OrientationTargetConfig

    def __init__(self, config: OrientationTargetConfig, robot: RobotModel) -> None:
        self.dim = 3
        super().__init__(config, robot)

    def compute(self, state: RobotState) -> None:
        rotation = state.frame_placement(self.frame_id).rotation
        self.error[:] = pin.log3(self.target.rotation.T @ rotation)
        self.jacobian[:] = state.frame_jacobian(self.frame_id, LOCAL)[3:]
        self.jdot_qdot[:] = state.frame_drift(self.frame_id, LOCAL)[3:]
