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
    damping: Annotated[float, Field(ge=0)] = 0.0  # ξ (1/s); 0: automatic
    damping_offset: Annotated[float, Field(ge=0)] = 0.5  # added to automatic ξ (mc_rtc default)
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
        self._xi_lower = np.zeros(robot.nv)  # automatic ξ per side, 0 while outside the zone
        self._xi_upper = np.zeros(robot.nv)
        self.lower = np.zeros(robot.nv)
        self.upper = np.zeros(robot.nv)

    def reset(self, state: RobotState) -> None:
        self._xi_lower[:] = 0.0
        self._xi_upper[:] = 0.0

    def _damper(self, d: np.ndarray, approach: np.ndarray, xi_auto: np.ndarray) -> np.ndarray:
        """Largest allowed approach speed (rad/s) toward one limit at distance d; inf outside the zone."""
        inside = d < self.d_i
        if self.cfg.damping > 0:
            xi = np.full_like(d, self.cfg.damping)
        else:
            entering = inside & (xi_auto == 0.0)
            span = (d - self.d_s) / (self.d_i - self.d_s)
            xi_auto[entering] = automatic_damping(approach[entering], span[entering], self.cfg.damping_offset)
            xi_auto[~inside] = 0.0
            xi = xi_auto
        return np.where(inside, xi * (d - self.d_s) / (self.d_i - self.d_s), np.inf)

    def update(self, state: RobotState) -> ConstraintRows:
        lim, dt, a = self.robot.limits, self.timestep, self.a_max
        q, v = state.q, state.v
        d_up = np.maximum(lim.upper - q, 0.0)
        d_lo = np.maximum(q - lim.lower, 0.0)
        # Fastest viable velocity after this step toward each limit (rad/s).
        stop_up = -a * dt + np.sqrt((a * dt) ** 2 + 2 * a * d_up)
        stop_lo = -a * dt + np.sqrt((a * dt) ** 2 + 2 * a * d_lo)
        v_hi = np.minimum(self.v_max, stop_up)
        v_lo = -np.minimum(self.v_max, stop_lo)
        hard_lo = np.clip((v_lo - v) / dt, -a, a)
        hard_hi = np.clip((v_hi - v) / dt, -a, a)
        hard_hi = np.maximum(hard_hi, hard_lo)  # from a non-viable start, brake as hard as allowed
        damp_hi = (np.minimum(self._damper(d_up, v, self._xi_upper), v_hi) - v) / dt
        damp_lo = (-np.minimum(self._damper(d_lo, -v, self._xi_lower), -v_lo) - v) / dt
        np.clip(damp_lo, hard_lo, hard_hi, out=self.lower)
        np.clip(damp_hi, self.lower, hard_hi, out=self.upper)
        if not self.cfg.torque:
            return ConstraintRows(self.lower, self.upper)
        h = state.nonlinear_effects()
        return ConstraintRows(self.lower, self.upper, state.mass_matrix(), -lim.effort - h, lim.effort - h)
