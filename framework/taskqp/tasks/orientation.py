"""``orientation``: a frame's rotation, e = log₃(R_targetᵀ R) in the frame (body) axes."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks.frame import FrameTask, OrientationTargetConfig, log_curvature


class OrientationTask(FrameTask):
    """3-D. With ω = J_ω q̇ the body angular velocity (angular rows of the LOCAL Jacobian), the error
    moves as ė = Jlog₃ ω, so J = Jlog₃ J_ω and J̇q̇ = Jlog₃ J̇_ω q̇ + (d/dt Jlog₃) ω. Jlog₃ = I only
    at e = 0: without it the damping is wrong at large errors."""

    Config = OrientationTargetConfig

    def __init__(self, config: OrientationTargetConfig, robot: RobotModel) -> None:
        self.dim = 3
        super().__init__(config, robot)

    def compute(self, state: RobotState) -> None:
        rotation = self.target.rotation.T @ state.frame_placement(self.frame_id).rotation
        self.error[:] = pin.log3(rotation)
        jlog = pin.Jlog3(rotation)
        angular = state.frame_jacobian(self.frame_id, LOCAL)[3:]
        np.dot(jlog, angular, out=self.jacobian)  # np.dot, not matmul: half the dispatch on small arrays
        omega = angular.dot(state.v)  # rad/s, body axes
        curvature = log_curvature(
            lambda s: pin.log3(rotation @ pin.exp3(s * omega)), self.error, math.sqrt(omega.dot(omega))
        )
        self.jdot_qdot[:] = jlog.dot(state.frame_drift(self.frame_id, LOCAL)[3:]) + curvature
