"""``joint_limits``: position (velocity damper), velocity, acceleration and optional torque limits.

All as bounds on q̈ for the controller's integrator q̇⁺ = q̇ + q̈ dt, q⁺ = q + q̇⁺ dt:

* acceleration: |q̈| ≤ a_max;
* velocity: |q̇⁺| ≤ v_max;
* position, hard: q̇⁺ never so fast toward a limit that braking at a_max could not stop before it
  (q̇⁺ ≤ −a dt + √(a² dt² + 2 a d), the discrete stopping condition at distance d), which also keeps
  q⁺ within the limit;
* position, damper (mc_rtc's): inside the interaction distance d_i, q̇⁺ ≥ −ξ (d − d_s)/(d_i − d_s),
  ξ = 0 meaning automatic damping, chosen when d crosses d_i as ξ = |q̇| (d_i − d_s)/(d − d_s) + offset.

The hard bounds always admit q̈ (they are the viable set); the damper is intersected with them and
gives way where it would make the box empty, so joint limits never make the QP infeasible.
Torque limits are rows: −τ_max ≤ M q̈ + h ≤ τ_max.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from taskqp.constraints.base import Constraint, ConstraintConfig, ConstraintRows, automatic_damping
from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState

Fraction = Annotated[float, Field(gt=0, lt=1)]


class JointLimitsConfig(ConstraintConfig):
    interaction_distance: Fraction = 0.1  # × joint range: where the damper starts
    safety_distance: Annotated[float, Field(ge=0, lt=1)] = 0.01  # × joint range: where it stops the joint
    damping: Annotated[float, Field(ge=0)] = 0.0  # ξ (rad/s, multiplies a ratio of distances); 0: automatic
    damping_offset: Annotated[float, Field(ge=0)] = 0.5  # rad/s added to automatic ξ (mc_rtc default)
    velocity: bool = True
    acceleration: bool = True
    torque: bool = False


class JointLimits(Constraint):
    """Bounds on q̈ that keep q, q̇, q̈ (and optionally τ) inside the robot module's limits."""

    Config = JointLimitsConfig

    def __init__(self, config: JointLimitsConfig, robot: RobotModel, timestep: float) -> None:
        super().__init__(config, robot, timestep)
        self.cfg = config
        lim = robot.limits
        span = lim.upper - lim.lower
        self.d_i = config.interaction_distance * span  # rad
        self.d_s = config.safety_distance * span
        self.a_max = lim.acceleration if config.acceleration else np.full(robot.nv, 1e3 * lim.acceleration)
        self.v_max = lim.velocity if config.velocity else np.full(robot.nv, np.inf)
        self.max_rows = robot.nv if config.torque else 0
        # Both sides at once, row 0 toward the upper limit, row 1 toward the lower one.
        self._xi = np.zeros((2, robot.nv))  # automatic ξ per side, 0 while outside the zone
        self._limits = np.stack([lim.upper, -lim.lower])
        self.lower = np.zeros(robot.nv)
        self.upper = np.zeros(robot.nv)

    def reset(self, state: RobotState) -> None:
        self._xi[:] = 0.0

    def _damper(self, d: np.ndarray, approach: np.ndarray) -> np.ndarray:
        """Largest allowed approach speed (rad/s) toward each limit at distance d; inf outside the zone."""
        inside = d < self.d_i
        span = (d - self.d_s) / (self.d_i - self.d_s)
        if self.cfg.damping > 0:
            xi = np.full_like(d, self.cfg.damping)
        else:
            xi = self._xi
            entering = inside & (xi == 0.0)
            xi[entering] = automatic_damping(approach[entering], span[entering], self.cfg.damping_offset)
            xi[~inside] = 0.0
        return np.where(inside, xi * span, np.inf)

    def update(self, state: RobotState) -> ConstraintRows:
        dt, a = self.timestep, self.a_max
        q, v = state.q, state.v
        approach = np.stack([v, -v])  # rad/s toward each limit
        d = np.maximum(self._limits - np.stack([q, -q]), 0.0)  # rad to each limit
        # Fastest viable approach speed after this step: braking at a_max still stops in time.
        hard = np.minimum(self.v_max, -a * dt + np.sqrt((a * dt) ** 2 + 2 * a * d))
        damped = np.minimum(self._damper(d, approach), hard)
        # Bounds on the approach acceleration toward each limit, hard then damped.
        hard_acc = np.clip((hard - approach) / dt, -a, a)
        damped_acc = (damped - approach) / dt
        hard_lo, hard_hi = -hard_acc[1], hard_acc[0]
        hard_hi = np.maximum(hard_hi, hard_lo)  # from a non-viable start, brake as hard as allowed
        np.clip(-damped_acc[1], hard_lo, hard_hi, out=self.lower)
        np.clip(damped_acc[0], self.lower, hard_hi, out=self.upper)
        if not self.cfg.torque:
            return ConstraintRows(self.lower, self.upper)
        h = state.nonlinear_effects()
        effort = self.robot.limits.effort
        return ConstraintRows(self.lower, self.upper, state.mass_matrix(), -effort - h, effort - h)
