"""``orientation``: a frame's rotation, e = log₃(R_targetᵀ R) in the frame (body) axes."""

from __future__ import annotations

from taskqp.robot.model import RobotModel
from taskqp.tasks.frame import LogFrameTask, OrientationTargetConfig


class OrientationTask(LogFrameTask):
    """3-D. With ω = J_ω q̇ the body angular velocity (angular rows of the LOCAL Jacobian), the error
    moves as ė = Jlog₃ ω, so J = Jlog₃ J_ω and J̇q̇ = Jlog₃ J̇_ω q̇ + (d/dt Jlog₃) ω. Jlog₃ = I only
    at e = 0: without it the damping is wrong at large errors."""

    Config = OrientationTargetConfig

    def __init__(self, config: OrientationTargetConfig, robot: RobotModel) -> None:
        self.dim = 3
        self.body_rows = slice(3, 6)
        super().__init__(config, robot)
