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

import math
from typing import Annotated

import numba
import numpy as np
from pydantic import Field

from taskqp.constraints.base import Constraint, ConstraintConfig, ConstraintRows, automatic_damping
from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState

Fraction = Annotated[float, Field(gt=0, lt=1)]


@numba.njit("UniTuple(f8, 2)(f8, f8, int64, int64, f8, f8, f8, f8, f8, f8, f8, f8[:, :])", cache=True)
def _side(
    d: float,
    approach: float,
    i: int,
    side: int,
    a: float,
    dt: float,
    v_max: float,
    d_i: float,
    d_s: float,
    damping: float,
    offset: float,
    xi: np.ndarray,
) -> tuple[float, float]:
    """(hard, damped) approach accelerations (rad/s²) toward one limit at distance ``d`` (rad)."""
    adt = a * dt
    # Fastest approach speed after this step from which braking at a_max still stops in time.
    hard = min(math.sqrt(adt * adt + 2.0 * a * d) - adt, v_max)
    damped = hard
    if d < d_i:  # inside the damper's zone
        span = (d - d_s) / (d_i - d_s)
        if damping > 0.0:
            gain = damping
        else:
            if xi[side, i] == 0.0:  # entering: ξ is chosen once
                xi[side, i] = automatic_damping(approach, span, offset)
            gain = xi[side, i]
        damped = min(damped, gain * span)
    else:
        xi[side, i] = 0.0
    return min(max((hard - approach) / dt, -a), a), (damped - approach) / dt


@numba.njit(
    "void(f8[:], f8[:], f8[:, :], f8[:], f8[:], f8[:], f8[:], f8, f8, f8, f8[:, :], f8[:], f8[:])", cache=True
)
def _bounds(
    q: np.ndarray,
    v: np.ndarray,
    limits: np.ndarray,
    a_max: np.ndarray,
    v_max: np.ndarray,
    d_i: np.ndarray,
    d_s: np.ndarray,
    dt: float,
    damping: float,
    offset: float,
    xi: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    """Fill ``lower``/``upper`` (rad/s², bounds on q̈) and update the automatic ξ (``xi``, per side).

    Compiled, one loop over the joints: the same arithmetic as numpy calls on 15-element arrays
    costs ~1 µs per call and ~35 calls a step. Side 0 is toward the upper limit (``limits[0]`` =
    upper), side 1 toward the lower one (``limits[1]`` = −lower), each as a distance d ≥ 0 and an
    approach speed.
    """
    for i in range(q.shape[0]):
        up = (max(limits[0, i] - q[i], 0.0), v[i])
        down = (max(limits[1, i] + q[i], 0.0), -v[i])
        hard_up, damped_up = _side(
            up[0], up[1], i, 0, a_max[i], dt, v_max[i], d_i[i], d_s[i], damping, offset, xi
        )
        hard_down, damped_down = _side(
            down[0], down[1], i, 1, a_max[i], dt, v_max[i], d_i[i], d_s[i], damping, offset, xi
        )
        lo = -hard_down
        hi = max(hard_up, lo)  # from a non-viable start, brake as hard as allowed
        # The damper gives way where it would leave [lo, hi].
        lower[i] = min(max(-damped_down, lo), hi)
        upper[i] = max(min(damped_up, hi), lower[i])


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
        nv = robot.nv
        self._limits = np.stack([lim.upper, -lim.lower])  # rad: side 0 toward upper, 1 toward lower
        self._xi = np.zeros((2, nv))  # automatic ξ per side, 0 while outside the zone
        self.lower = np.zeros(nv)
        self.upper = np.zeros(nv)
        self._rows = ConstraintRows(self.lower, self.upper)  # the same arrays every step

    def reset(self, state: RobotState) -> None:
        self._xi[:] = 0.0

    def update(self, state: RobotState) -> ConstraintRows:
        cfg = self.cfg
        _bounds(
            state.q,
            state.v,
            self._limits,
            self.a_max,
            self.v_max,
            self.d_i,
            self.d_s,
            self.timestep,
            cfg.damping,
            cfg.damping_offset,
            self._xi,
            self.lower,
            self.upper,
        )
        if not self.cfg.torque:
            return self._rows
        h = state.nonlinear_effects()
        effort = self.robot.limits.effort
        return ConstraintRows(self.lower, self.upper, state.mass_matrix(), -effort - h, effort - h)
