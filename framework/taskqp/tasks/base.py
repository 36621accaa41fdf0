"""The task contract.

A task drives a quantity with error e(q) (dimension ``dim``) whose velocity is J q̇ and whose
acceleration is J q̈ + J̇q̇. Its desired acceleration is a stiffness/damping law

    a* = −K e − D ė + a_ref,   ė = J q̇ − v_ref,   D = 2√K by default,

and its cost is w ‖W (J q̈ + J̇q̇ − a*)‖², given to the solver as rows A q̈ ≈ b with
A = √w W J and b = √w W (a* − J̇q̇). J must be the true derivative of e (∂e/∂q at every q, not
only at e = 0); v_ref and a_ref are references for ė and ë. Subclasses implement
:meth:`Task.compute` (e, J, J̇q̇) and :meth:`Task.hold` (target := current value); the base class
does the rest. With ``joints``, ė still uses the full J; the rows use only the selected columns.
Rows are backend-neutral numpy arrays.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Annotated, Any, ClassVar

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState

NonNegative = Annotated[float, Field(ge=0)]


LAW_TYPES = (
    "f8[:], f8[:, :], f8[:], f8[:], f8[:], f8[:], f8, f8, f8, f8[:], b1[:], f8[:], f8[:], f8[:, :], f8[:]"
)


@numba.njit(f"void({LAW_TYPES})", cache=True)
def _rows(
    error: np.ndarray,
    J: np.ndarray,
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
    """:meth:`Task.update`'s law, one row at a time (compiled: the same with numpy is ~10 small-array
    calls): ė = J q̇ − v_ref with the full J, then J's ``unselected`` columns zeroed (in place),
    a* = −K e − D ė + a_ref, A = s J, b = s (a* − J̇q̇) with s = √w · dim_weight."""
    for i in range(error.shape[0]):
        scale = root_weight * dim_weight[i]
        e_dot = 0.0
        for j in range(J.shape[1]):
            e_dot += J[i, j] * v[j]
        e_dot -= ref_velocity[i]
        error_velocity[i] = e_dot
        desired[i] = error[i] * -stiffness - damping * e_dot + ref_acceleration[i]
        b[i] = (desired[i] - jdot_qdot[i]) * scale
        for j in range(J.shape[1]):
            if unselected[j]:
                J[i, j] = 0.0
            A[i, j] = J[i, j] * scale


class TaskConfig(BaseModel):
    """Keys every task accepts in YAML."""

    model_config = ConfigDict(extra="forbid")

    type: str
    name: str | None = None  # defaults to the type; unique among tasks
    weight: NonNegative = 1.0
    stiffness: NonNegative = 1.0  # 1/s²
    damping: NonNegative | None = None  # 1/s; None: 2√stiffness (critical damping)
    dim_weight: list[NonNegative] | None = None  # one per task dimension
    joints: list[str] | None = None  # joints the task may use; None: all controlled joints


class Task(ABC):
    """Base of all tasks; see the module docstring for the math."""

    Config: ClassVar[type[TaskConfig]] = TaskConfig
    dim: int

    def __init__(self, config: TaskConfig, robot: RobotModel) -> None:
        """Build from a validated config; unknown joints/frames raise ConfigError with a key path."""
        self.config = config
        self.robot = robot
        self.name = config.name or config.type
        self.weight = config.weight
        self.stiffness = config.stiffness
        self._damping = config.damping
        nv = robot.nv
        self.error = np.zeros(self.dim)
        self.error_velocity = np.zeros(self.dim)
        self.jacobian = np.zeros((self.dim, nv))
        self.jdot_qdot = np.zeros(self.dim)
        self.ref_velocity = np.zeros(self.dim)
        self.ref_acceleration = np.zeros(self.dim)
        self.desired_acceleration = np.zeros(self.dim)
        self.A = np.zeros((self.dim, nv))
        self.b = np.zeros(self.dim)
        if config.dim_weight is not None and len(config.dim_weight) != self.dim:
            from taskqp.errors import ConfigError

            raise ConfigError(f"needs {self.dim} values, got {len(config.dim_weight)}", loc=("dim_weight",))
        self.dim_weight = np.ones(self.dim) if config.dim_weight is None else np.array(config.dim_weight)
        self.selection: np.ndarray | None = None  # joints the rows may use (bool, nv)
        self._unselected: np.ndarray | None = None
        self._none_unselected = np.zeros(nv, dtype=bool)  # what update's kernel takes without selection
        if config.joints is not None:
            mask = np.zeros(nv, dtype=bool)
            for i, joint in enumerate(config.joints):
                mask[robot.joint_index(joint, loc=("joints", i))] = True
            self.selection, self._unselected = mask, ~mask

    @property
    def damping(self) -> float:
        return 2.0 * math.sqrt(self.stiffness) if self._damping is None else self._damping

    @damping.setter
    def damping(self, value: float | None) -> None:
        self._damping = value

    target_given = False  # set by subclasses whose config named a target

    @abstractmethod
    def hold(self, state: RobotState) -> None:
        """Make the current value the target in every dimension (e = 0): the task then asks for no motion."""

    def reset(self, state: RobotState) -> None:
        """Called at controller start: a target the config did not give becomes the current value."""
        if not self.target_given:
            self.hold(state)

    @abstractmethod
    def compute(self, state: RobotState) -> None:
        """Fill ``self.error``, ``self.jacobian`` and ``self.jdot_qdot`` at ``state``."""

    def update(self, state: RobotState) -> None:
        """Compute e, J, J̇q̇, then a* and the weighted rows (A, b)."""
        self.compute(state)
        _rows(*self._law(state))

    def _law(self, state: RobotState) -> tuple[Any, ...]:
        """The arguments of the law's kernel (:func:`_rows`), for subclasses that fuse it with their own."""
        # ė from the full J: the damping acts on the error's real rate, whichever joints move it;
        # only the rows are restricted to the selected joints.
        return (
            self.error,
            self.jacobian,
            state.v,
            self.ref_velocity,
            self.ref_acceleration,
            self.jdot_qdot,
            self.stiffness,
            self.damping,
            math.sqrt(self.weight),
            self.dim_weight,
            self._none_unselected if self._unselected is None else self._unselected,
            self.error_velocity,
            self.desired_acceleration,
            self.A,
            self.b,
        )

    def error_norm(self) -> float:
        e = self.error
        return math.sqrt(e.dot(e))  # np.linalg.norm's own formula for a vector, without its checks
