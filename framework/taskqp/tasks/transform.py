"""``transform``: a frame's full pose, e = log₆(M_target⁻¹ M) as a body twist (linear first)."""

from __future__ import annotations

from taskqp.robot.model import RobotModel
from taskqp.tasks.frame import LogFrameTask, PoseTargetConfig


class TransformTask(LogFrameTask):
    """6-D. With ν = J_b q̇ the body twist (LOCAL Jacobian), the error moves as ė = Jlog₆ ν, so
    J = Jlog₆ J_b and J̇q̇ = Jlog₆ J̇_b q̇ + (d/dt Jlog₆) ν. Jlog₆ = I only at e = 0."""

    Config = PoseTargetConfig

    def __init__(self, config: PoseTargetConfig, robot: RobotModel) -> None:
        self.dim = 6
        self.body_rows = slice(0, 6)
        super().__init__(config, robot)
