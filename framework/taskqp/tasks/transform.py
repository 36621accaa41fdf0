"""``transform``: a frame's full pose, e = log₆(M_target⁻¹ M) as a body twist (linear first)."""

from __future__ import annotations

import pinocchio as pin

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks.frame import FrameTask, PoseTargetConfig


class TransformTask(FrameTask):
    """6-D; velocity is the body twist J q̇ (LOCAL Jacobian), J̇q̇ the LOCAL spatial drift."""

    Config = PoseTargetConfig

    def __init__(self, config: PoseTargetConfig, robot: RobotModel) -> None:
        self.dim = 6
        super().__init__(config, robot)

    def compute(self, state: RobotState) -> None:
        self.error[:] = pin.log6(self.target.actInv(state.frame_placement(self.frame_id))).vector
        self.jacobian[:] = state.frame_jacobian(self.frame_id, LOCAL)
        self.jdot_qdot[:] = state.frame_drift(self.frame_id, LOCAL)
