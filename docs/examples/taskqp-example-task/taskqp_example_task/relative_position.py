"""``relative_position``: the origin of ``frame`` relative to the origin of ``relative_to``, in world axes.

    e = (p_frame − p_ref) − offset
    J = J_frame − J_ref          (linear rows of the LOCAL_WORLD_ALIGNED frame Jacobians)
    J̇q̇ = a_frame − a_ref        (classical linear drift accelerations at q̈ = 0, world axes)

Both frames may move, so the task can, for example, hold two hands a fixed distance apart while
a posture task or another plugin moves them together.
"""

from __future__ import annotations

import numpy as np
from taskqp.errors import ConfigError
from taskqp.robot.model import RobotModel
from taskqp.robot.state import LWA, RobotState
from taskqp.tasks.base import Task, TaskConfig


class RelativePositionConfig(TaskConfig):
    """The keys of every task (weight, stiffness, ...) plus these three."""

    frame: str
    relative_to: str
    offset: tuple[float, float, float] | None = None  # m, world axes; None: the offset at start


class RelativePositionTask(Task):
    """3-D task on p_frame − p_ref; see the module docstring for e, J and J̇q̇."""

    Config = RelativePositionConfig

    def __init__(self, config: RelativePositionConfig, robot: RobotModel) -> None:
        self.dim = 3  # before super().__init__, which sizes the buffers from it
        super().__init__(config, robot)
        self.frame_id = robot.frame_id(config.frame, loc=("frame",))
        self.ref_id = robot.frame_id(config.relative_to, loc=("relative_to",))
        if self.ref_id == self.frame_id:
            raise ConfigError("must differ from 'frame'", loc=("relative_to",))
        self.offset = np.zeros(3) if config.offset is None else np.array(config.offset, dtype=float)
        self.target_given = config.offset is not None

    def relative(self, state: RobotState) -> np.ndarray:
        """p_frame − p_ref (m, world axes) at ``state``."""
        p_frame = state.frame_placement(self.frame_id).translation
        return p_frame - state.frame_placement(self.ref_id).translation

    def hold(self, state: RobotState) -> None:
        self.offset[:] = self.relative(state)

    def set_target(self, offset: np.ndarray) -> None:
        """A new target offset (m, world axes), e.g. from a plugin."""
        self.offset[:] = offset

    def compute(self, state: RobotState) -> None:
        np.subtract(self.relative(state), self.offset, out=self.error)
        np.subtract(
            state.frame_jacobian(self.frame_id, LWA)[:3],
            state.frame_jacobian(self.ref_id, LWA)[:3],
            out=self.jacobian,
        )
        np.subtract(
            state.frame_drift(self.frame_id, LWA)[:3],
            state.frame_drift(self.ref_id, LWA)[:3],
            out=self.jdot_qdot,
        )
