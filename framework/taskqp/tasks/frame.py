"""What the frame tasks share: a frame by name, a target placement from YAML, the log's curvature."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
from pydantic import model_validator

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState
from taskqp.tasks.base import Task, TaskConfig

CURVATURE_STEP = 1e-3  # ‖h ν‖ (rad or m) of the second difference below: error ~1e-8 up to 3 rad


def log_curvature(log_along: Callable[[float], np.ndarray], error: np.ndarray, speed: float) -> np.ndarray:
    """(d/dt Jlog) ν = d²/ds² log(M exp(s ν)) at s = 0, for a log error moving along the body twist ν
    (‖ν‖ = ``speed``): the part of ë that Jlog J̇_body q̇ leaves out. pinocchio has Hlog3 (off below
    ~1e-3 rad and NaN at 0 in 4.1) and no second derivative of log6, so this is a central second
    difference of its exact log; ``log_along(s)`` is log(M exp(s ν)), ``error`` that at s = 0."""
    if speed == 0.0:
        return np.zeros_like(error)
    h = CURVATURE_STEP / speed  # s
    return (log_along(h) - 2.0 * error + log_along(-h)) / (h * h)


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
