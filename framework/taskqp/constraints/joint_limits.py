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
        # Both sides at once: row 0 toward the upper limit, row 1 toward the lower one. Every step
        # works in these preallocated buffers: this runs each control cycle.
        nv = robot.nv
        self._sign = np.array([[1.0], [-1.0]])
        self._limits = np.stack([lim.upper, -lim.lower])
        self._a = np.broadcast_to(self.a_max, (2, nv))
        self._adt = self.a_max * timestep
        self._adt2 = self._adt**2
        self._two_a = 2.0 * self.a_max
        self._inv_zone = 1.0 / (self.d_i - self.d_s)
        self._xi = np.zeros((2, nv))  # automatic ξ per side, 0 while outside the zone
        self._d, self._approach, self._hard, self._damped = (np.zeros((2, nv)) for _ in range(4))
        self._inside = np.zeros((2, nv), dtype=bool)
        self._lo, self._hi = np.zeros(nv), np.zeros(nv)
        self.lower = np.zeros(nv)
        self.upper = np.zeros(nv)

    def reset(self, state: RobotState) -> None:
        self._xi[:] = 0.0

    def _damper(self, out: np.ndarray) -> None:
        """Lower ``out`` (allowed approach speeds, rad/s) to the damper's inside the zone."""
        d, inside = self._d, self._inside
        span = (d - self.d_s) * self._inv_zone
        if self.cfg.damping > 0:
            xi = np.full_like(d, self.cfg.damping)
        else:
            xi = self._xi
            entering = inside & (xi == 0.0)
            xi[entering] = automatic_damping(
                self._approach[entering], span[entering], self.cfg.damping_offset
            )
            xi[~inside] = 0.0
        np.minimum(out, np.where(inside, xi * span, np.inf), out=out)

    def update(self, state: RobotState) -> ConstraintRows:
        d, approach, hard, damped = self._d, self._approach, self._hard, self._damped
        np.multiply(self._sign, state.q, out=d)
        np.subtract(self._limits, d, out=d)
        np.maximum(d, 0.0, out=d)  # rad to each limit
        np.multiply(self._sign, state.v, out=approach)  # rad/s toward each limit
        # Fastest viable approach speed after this step: braking at a_max still stops in time.
        np.multiply(d, self._two_a, out=hard)
        hard += self._adt2
        np.sqrt(hard, out=hard)
        hard -= self._adt
        np.minimum(hard, self.v_max, out=hard)
        damped[:] = hard
        np.less(d, self.d_i, out=self._inside)
        if self._inside.any():
            self._damper(damped)
        else:
            self._xi[:] = 0.0
        # Approach accelerations toward each limit (rad/s²): hard ones clipped to ±a_max.
        hard -= approach
        hard /= self.timestep
        np.minimum(hard, self._a, out=hard)
        np.maximum(hard, -self._a, out=hard)
        damped -= approach
        damped /= self.timestep
        lo, hi = self._lo, self._hi
        np.negative(hard[1], out=lo)
        np.maximum(hard[0], lo, out=hi)  # from a non-viable start, brake as hard as allowed
        # The damper gives way where it would leave [lo, hi].
        np.negative(damped[1], out=self.lower)
        np.maximum(self.lower, lo, out=self.lower)
        np.minimum(self.lower, hi, out=self.lower)
        np.minimum(damped[0], hi, out=self.upper)
        np.maximum(self.upper, self.lower, out=self.upper)
        if not self.cfg.torque:
            return ConstraintRows(self.lower, self.upper)
        h = state.nonlinear_effects()
        effort = self.robot.limits.effort
        return ConstraintRows(self.lower, self.upper, state.mass_matrix(), -effort - h, effort - h)
