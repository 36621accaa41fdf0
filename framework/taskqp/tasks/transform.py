"""``transform``: a frame's full pose, e = log₆(M_target⁻¹ M) as a body twist (linear first)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks.frame import FrameTask, PoseTargetConfig, log_curvature


class TransformTask(FrameTask):
    """6-D. With ν = J_b q̇ the body twist (LOCAL Jacobian), the error moves as ė = Jlog₆ ν, so
    J = Jlog₆ J_b and J̇q̇ = Jlog₆ J̇_b q̇ + (d/dt Jlog₆) ν. Jlog₆ = I only at e = 0."""

    Config = PoseTargetConfig

    def __init__(self, config: PoseTargetConfig, robot: RobotModel) -> None:
        self.dim = 6
        super().__init__(config, robot)

    def compute(self, state: RobotState) -> None:
        pose = self.target.actInv(state.frame_placement(self.frame_id))
        self.error[:] = pin.log6(pose).vector
        jlog = pin.Jlog6(pose)
        body = state.frame_jacobian(self.frame_id, LOCAL)
        np.dot(jlog, body, out=self.jacobian)  # np.dot, not matmul: half the dispatch on small arrays
        twist = body.dot(state.v)  # m/s and rad/s, body axes
        curvature = log_curvature(
            lambda s: pin.log6(pose * pin.exp6(s * twist)).vector, self.error, math.sqrt(twist.dot(twist))
        )
        self.jdot_qdot[:] = jlog.dot(state.frame_drift(self.frame_id, LOCAL)) + curvature
