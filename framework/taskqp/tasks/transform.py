"""``transform``: a frame's full pose, e = log₆(M_target⁻¹ M) as a body twist (linear first)."""

from __future__ import annotations

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks.frame import FrameTask, PoseTargetConfig
from taskqp.tasks.lie import frame_log


class TransformTask(FrameTask):
    """6-D. With ν = J_b q̇ the body twist (LOCAL Jacobian), the error moves as ė = Jlog₆ ν, so
    J = Jlog₆ J_b and J̇q̇ = Jlog₆ J̇_b q̇ + (d/dt Jlog₆) ν. Jlog₆ = I only at e = 0."""

    Config = PoseTargetConfig

    def __init__(self, config: PoseTargetConfig, robot: RobotModel) -> None:
        self.dim = 6
        super().__init__(config, robot)

    def compute(self, state: RobotState) -> None:
        frame_log(  # one compiled call (lie.py): pinocchio's log6, Jlog6, exp6 from Python are ~8 calls
            self.target.homogeneous,
            state.frame_placement(self.frame_id).homogeneous,
            state.frame_jacobian(self.frame_id, LOCAL),
            state.frame_drift(self.frame_id, LOCAL),
            state.v,
            self.error,
            self.jacobian,
            self.jdot_qdot,
        )
