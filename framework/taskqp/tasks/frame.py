"""What the frame tasks share: a frame by name, a target placement from YAML."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from pydantic import model_validator

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState
from taskqp.tasks.base import Task, TaskConfig


class FrameTaskConfig(TaskConfig):
    frame: str


class PositionTargetConfig(FrameTaskConfig):
    position: tuple[float, float, float] | None = None  # m, world; None: the position at start


class OrientationTargetConfig(FrameTaskConfig):
    rpy: tuple[float, float, float] | None = None  # rad, world roll-pitch-yaw; None: orientation at start
    quaternion: tuple[float, float, float, float] | None = None  # (x, y, z, w), alternative to rpy

    @model_validator(mode="after")
    def _one_orientation(self) -> OrientationTargetConfig:
        if self.rpy is not None and self.quaternion is not None:
            raise ValueError("give rpy or quaternion, not both")
        return self

    def rotation(self) -> np.ndarray | None:
        if self.rpy is not None:
            return pin.rpy.rpyToMatrix(*self.rpy)
        if self.quaternion is not None:
            x, y, z, w = self.quaternion
            return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        return None


class PoseTargetConfig(PositionTargetConfig, OrientationTargetConfig):
    pass


class FrameTask(Task):
    """Holds ``frame_id`` and a target placement ``target``; subclasses choose the error."""

    Config = FrameTaskConfig

    def __init__(self, config: FrameTaskConfig, robot: RobotModel) -> None:
        super().__init__(config, robot)
        self.frame_id = robot.frame_id(config.frame, loc=("frame",))
        self.target = pin.SE3.Identity()
        position = getattr(config, "position", None)
        rotation = config.rotation() if isinstance(config, OrientationTargetConfig) else None
        if position is not None:
            self.target.translation = np.array(position)
        if rotation is not None:
            self.target.rotation = rotation
        self._position_given = position is not None
        self._rotation_given = rotation is not None

    def hold(self, state: RobotState) -> None:
        self.target = state.frame_placement(self.frame_id).copy()

    def reset(self, state: RobotState) -> None:
        current = state.frame_placement(self.frame_id)
        if not self._position_given:
            self.target.translation = current.translation.copy()
        if not self._rotation_given:
            self.target.rotation = current.rotation.copy()

    def set_target(self, target: pin.SE3) -> None:
        self.target = target.copy()
