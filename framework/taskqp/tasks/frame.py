"""What the frame tasks share: a frame by name, a target placement from YAML."""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
import pinocchio as pin
from pydantic import model_validator

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks.base import LAW_TYPES, Task, TaskConfig, _rows
from taskqp.tasks.lie import frame_log


@numba.njit(f"void(f8[:, :], f8[:, :], f8[:, :], f8[:], {LAW_TYPES})", cache=True)
def _log_rows(
    target: np.ndarray,
    placement: np.ndarray,
    body_jacobian: np.ndarray,
    body_drift: np.ndarray,
    error: np.ndarray,
    jacobian: np.ndarray,
    v: np.ndarray,
    ref_velocity: np.ndarray,
    ref_acceleration: np.ndarray,
    jdot_qdot: np.ndarray,
    stiffness: float,
    damping: float,
    root_weight: float,
    dim_weight: np.ndarray,
    unselected: np.ndarray,
    error_velocity: np.ndarray,
    desired: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
) -> None:
    """:func:`lie.frame_log` (e, J, J̇q̇) then the task law (:func:`base._rows`) in one call: frame_log's
    first four arguments, then the law's."""
    frame_log(target, placement, body_jacobian, body_drift, v, error, jacobian, jdot_qdot)
    _rows(
        error,
        jacobian,
        v,
        ref_velocity,
        ref_acceleration,
        jdot_qdot,
        stiffness,
        damping,
        root_weight,
        dim_weight,
        unselected,
        error_velocity,
        desired,
        A,
        b,
    )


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


class LogFrameTask(FrameTask):
    """A frame task whose error is a log map (:func:`lie.frame_log`) on ``body_rows`` of the frame's
    LOCAL Jacobian and drift: all six for log₆, the angular three for log₃."""

    body_rows: slice

    def _frame(self, state: RobotState) -> tuple[Any, Any, Any, Any]:
        rows = self.body_rows
        return (
            self.target.homogeneous,
            state.frame_placement(self.frame_id).homogeneous,
            state.frame_jacobian(self.frame_id, LOCAL)[rows],
            state.frame_drift(self.frame_id, LOCAL)[rows],
        )

    def compute(self, state: RobotState) -> None:
        frame_log(*self._frame(state), state.v, self.error, self.jacobian, self.jdot_qdot)

    def update(self, state: RobotState) -> None:
        """:meth:`Task.update` as one compiled call (frame_log, then the law), unless a subclass
        computes e, J, J̇q̇ its own way."""
        if type(self).compute is not LogFrameTask.compute:
            super().update(state)
            return
        _log_rows(*self._frame(state), *self._law(state))
