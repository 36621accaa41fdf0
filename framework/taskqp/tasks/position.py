"""``position``: a frame's origin, e = p − p_target in the world frame."""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from taskqp.robot.model import RobotModel
from taskqp.robot.state import LWA, RobotState
from taskqp.tasks.base import LAW_TYPES, _rows
from taskqp.tasks.frame import FrameTask, PositionTargetConfig


@numba.njit("void(f8[:, :], f8[:, :], f8[:, :], f8[:], f8[:], f8[:, :], f8[:])", cache=True)
def _position(
    target: np.ndarray,
    placement: np.ndarray,
    frame_jacobian: np.ndarray,
    frame_drift: np.ndarray,
    error: np.ndarray,
    jacobian: np.ndarray,
    jdot_qdot: np.ndarray,
) -> None:
    """e = p − p_target (m, world; ``target`` and ``placement`` homogeneous 4×4), J and J̇q̇ the linear
    rows of the frame's LOCAL_WORLD_ALIGNED Jacobian and classical drift."""
    for i in range(3):
        error[i] = placement[i, 3] - target[i, 3]
        jdot_qdot[i] = frame_drift[i]
        for j in range(jacobian.shape[1]):
            jacobian[i, j] = frame_jacobian[i, j]


@numba.njit(f"void(f8[:, :], f8[:, :], f8[:, :], f8[:], {LAW_TYPES})", cache=True)
def _position_rows(
    target: np.ndarray,
    placement: np.ndarray,
    frame_jacobian: np.ndarray,
    frame_drift: np.ndarray,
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
    """:func:`_position` then the task law (:func:`base._rows`) in one call."""
    _position(target, placement, frame_jacobian, frame_drift, error, jacobian, jdot_qdot)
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


class PositionTask(FrameTask):
    """3-D; J is the linear part of the LOCAL_WORLD_ALIGNED frame Jacobian, J̇q̇ the classical drift."""

    Config = PositionTargetConfig

    def __init__(self, config: PositionTargetConfig, robot: RobotModel) -> None:
        self.dim = 3
        super().__init__(config, robot)

    def _frame(self, state: RobotState) -> tuple[Any, Any, Any, Any]:
        return (
            self.target.homogeneous,
            state.frame_placement(self.frame_id).homogeneous,
            state.frame_jacobian(self.frame_id, LWA),
            state.frame_drift(self.frame_id, LWA),
        )

    def compute(self, state: RobotState) -> None:
        _position(*self._frame(state), self.error, self.jacobian, self.jdot_qdot)

    def update(self, state: RobotState) -> None:
        """:meth:`Task.update` as one compiled call, unless a subclass computes e, J, J̇q̇ its own way."""
        if type(self).compute is not PositionTask.compute:
            super().update(state)
            return
        _position_rows(*self._frame(state), *self._law(state))
