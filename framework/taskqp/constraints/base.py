"""The constraint contract.

A constraint restricts the decision variable q̈ (rad/s²) through backend-neutral numpy rows:
box bounds ``lower ≤ q̈ ≤ upper`` and/or general rows ``row_lower ≤ C q̈ ≤ row_upper``. It never
knows which QP library runs. The number of general rows may change from step to step (e.g. only
collision pairs within reach) but never exceeds :attr:`Constraint.max_rows`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict

from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState

INFINITY = 1e20  # what QP backends take for "unbounded"
MIN_DAMPER_SPAN = 0.1  # (d − d_s)/(d_i − d_s) floor when choosing automatic ξ: entering deep inside
# the zone (or past d_s) must not make ξ, and so the demanded push-back, explode.


@numba.njit(
    "float64(float64, float64, float64)", cache=True
)  # compiled: called from the constraints' compiled kernels, scalars or arrays
def automatic_damping(approach_speed: float, span: float, offset: float) -> float:
    """mc_rtc's automatic ξ on entering the zone: satisfied on entry, plus ``offset``.

    ``approach_speed`` is −ḋ (positive when closing in), ``span`` is (d − d_s)/(d_i − d_s).
    """
    return np.maximum(approach_speed, 0.0) / np.maximum(span, MIN_DAMPER_SPAN) + offset


class ConstraintConfig(BaseModel):
    """Keys every constraint accepts in YAML."""

    model_config = ConfigDict(extra="forbid")

    type: str
    name: str | None = None  # defaults to the type; unique among constraints


@dataclass
class ConstraintRows:
    """What a constraint gives the solver at one step; ``None`` fields are absent."""

    lower: np.ndarray | None = None  # (nv,) bound on q̈
    upper: np.ndarray | None = None  # (nv,)
    matrix: np.ndarray | None = None  # (m, nv), m ≤ max_rows
    row_lower: np.ndarray | None = None  # (m,)
    row_upper: np.ndarray | None = None  # (m,)

    @property
    def rows(self) -> int:
        return 0 if self.matrix is None else self.matrix.shape[0]


class Constraint(ABC):
    """Base of all constraints."""

    Config: ClassVar[type[ConstraintConfig]] = ConstraintConfig
    max_rows: int = 0  # general rows at most; 0 for bounds-only constraints

    def __init__(self, config: ConstraintConfig, robot: RobotModel, timestep: float) -> None:
        self.config = config
        self.robot = robot
        self.timestep = timestep  # s, the controller's integration step
        self.name = config.name or config.type

    def reset(self, state: RobotState) -> None:  # noqa: B027 - most constraints keep no state
        """Called at controller start."""

    @abstractmethod
    def update(self, state: RobotState) -> ConstraintRows:
        """The rows at ``state`` (q_d, q̇_d of the controller)."""
