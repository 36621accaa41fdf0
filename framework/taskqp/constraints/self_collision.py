"""``self_collision``: a braking bound and a velocity damper on the distance of each self-collision pair.

For a pair at distance d with witness points p₁, p₂ and normal n (coal's, from body 1 to body 2),
ḋ = nᵀ(J_{p₂} − J_{p₁}) q̇ =: J_d q̇, and after one step of the integrator ḋ⁺ = ḋ + J_d q̈ dt (the
J̇q̇ term of d̈ is neglected, as in mc_rtc). Each pair has one row, always in the same slot, whose
lower bound on ḋ⁺ is the larger of

* the **braking bound** (hard, like joint_limits' position bound): the pair never approaches so fast
  that braking at a_b could not stop it before d_s, −ḋ⁺ ≤ −a_b dt + √(a_b² dt² + 2 a_b (d − d_s)), the
  discrete stopping condition. a_b = ``braking`` × Σ_j |J_d,j| a_max,j, a share of the deceleration
  the acceleration box gives the pair (the rest is left to the other pairs and to J_d's change);
* the **damper** (mc_rtc's), ḋ⁺ ≥ −ξ (d − d_s)/(d_i − d_s), once the pair is in its zone: d < d_i, or
  d + ḋ·``lookahead`` < d_i (a fast pair enters early, not one step before d_s). ξ = 0 selects
  automatic damping: on entry ξ = −ḋ (d_i − d_s)/(d − d_s) + offset, satisfied on entry, so the
  approach speed then decays with the distance. The damper never asks more than a_b: past that it
  gives way to the braking bound.

A bound beyond the box's full deceleration (the pair came in faster than the braking bound allows:
J_d changes within a step) is lowered to it, braking as hard as the box allows, and counted
(``saturated_rows``); the solver's relaxation then only counts rows that the joint limits' narrower
box cannot meet.

Inside d_s both give ḋ⁺ ≥ 0: the pair is held, not pushed apart (several pairs demanding separation
within one step, under acceleration limits, make the QP infeasible; the tasks move it out). A row that
cannot bind (it asks less than the box's full reach in the other direction) has no bound, so far
pairs cost the solver nothing. Distances come from one batched pinocchio/coal query per step
(:meth:`RobotModel.geometry_data`: no state carried between calls).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
import pinocchio as pin
from pydantic import Field

from taskqp.constraints.base import INFINITY, Constraint, ConstraintConfig, ConstraintRows, automatic_damping
from taskqp.errors import ConfigError
from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState

Positive = Annotated[float, Field(gt=0)]
_FULL = 1.0 - 1e-9  # the box's full reach, just inside it so the solver's relaxation does not count it


class SelfCollisionConfig(ConstraintConfig):
    interaction_distance: Positive = 0.05  # m, d_i, for pairs that do not set their own
    safety_distance: Annotated[float, Field(ge=0)] = 0.01  # m, d_s, likewise
    # m added to every pair's d_i and d_s, module-given ones included: clearance for a robot that
    # lags its command (Pepper's arm is several degrees, i.e. centimetres, behind q_d).
    margin: Annotated[float, Field(ge=0)] = 0.0
    damping: Annotated[float, Field(ge=0)] = 0.0  # ξ (m/s, multiplies a ratio of distances); 0: automatic
    damping_offset: Annotated[float, Field(ge=0)] = 0.1  # m/s added to automatic ξ (mc_rtc default)
    lookahead: Annotated[float, Field(ge=0)] = 0.3  # s: the damper starts where ḋ·lookahead reaches d_i
    braking: Annotated[float, Field(gt=0, le=1)] = 0.3  # share of the box's deceleration a pair counts on


def _wrenches(normal: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Rows [n, p × n] for k normals and points (k, 3) → (k, 6); np.cross costs ~15 µs here."""
    out = np.empty((normal.shape[0], 6))
    out[:, :3] = normal
    nx, ny, nz = normal.T
    px, py, pz = point.T
    out[:, 3] = py * nz - pz * ny
    out[:, 4] = pz * nx - px * nz
    out[:, 5] = px * ny - py * nx
    return out


class SelfCollision(Constraint):
    """One row per geometry pair of the robot module's self-collision pairs, in a fixed slot."""

    Config = SelfCollisionConfig

    def __init__(self, config: SelfCollisionConfig, robot: RobotModel, timestep: float) -> None:
        super().__init__(config, robot, timestep)
        self.cfg = config
        geom = robot.geometry_model
        self.pairs = robot.collision_pairs
        n = len(self.pairs)
        self.max_rows = n
        self.d_i = config.margin + np.array(
            [p.interaction_distance or config.interaction_distance for p in self.pairs]
        )
        self.d_s = config.margin + np.array(
            [
                p.safety_distance if p.safety_distance is not None else config.safety_distance
                for p in self.pairs
            ]
        )
        if np.any(self.d_s >= self.d_i):
            raise ConfigError("safety_distance must be below interaction_distance", loc=("safety_distance",))
        cp = geom.collisionPairs
        model = robot.model
        # Columns of the WORLD joint Jacobian (pinocchio's data.J) that move each pair's bodies.
        support = np.zeros((model.njoints, robot.nv))
        for j in range(1, model.njoints):
            for k in model.supports[j][1:]:
                support[j, model.joints[k].idx_v] = 1.0
        first = [geom.geometryObjects[cp[p.geometry_pair_index].first].parentJoint for p in self.pairs]
        second = [geom.geometryObjects[cp[p.geometry_pair_index].second].parentJoint for p in self.pairs]
        self._support1 = support[first]  # (pairs, nv)
        self._support2 = support[second]
        self._a_max = robot.limits.acceleration  # rad/s², what the box gives at most
        self.distances = np.full(n, np.inf)  # m, last computed, for logs and tests
        self._xi = np.zeros(n)
        self._results: list = []
        self._results_of: object = None
        self._upper = np.full(n, INFINITY)
        self.saturated_rows = 0  # rows at the box's full deceleration at the last update
        self.saturated_total = 0  # summed since reset

    def reset(self, state: RobotState) -> None:
        self._xi[:] = 0.0
        self.saturated_rows = self.saturated_total = 0

    def update(self, state: RobotState) -> ConstraintRows:
        """Row k is pair k: its braking bound, and its damper inside the (looked-ahead) zone."""
        geom, gdata = state.geometry()
        pin.computeDistances(geom, gdata)
        if self._results_of is not gdata:  # wrapping each result costs µs: keep the wrappers
            self._results = [gdata.distanceResults[p.geometry_pair_index] for p in self.pairs]
            self._results_of = gdata
        results = self._results
        d = self.distances
        d[:] = [r.min_distance for r in results]
        normal = np.array([r.normal for r in results])  # (k, 3), from body 1 to body 2
        p1 = np.array([r.getNearestPoint1() for r in results])  # (k, 3), world
        p2 = np.array([r.getNearestPoint2() for r in results])
        # With a WORLD spatial Jacobian (v₀, ω): v_p = v₀ + ω × p, so nᵀ v_p = [n, p × n]ᵀ (v₀, ω).
        J = state.data.J
        jd = (_wrenches(normal, p2) @ J) * self._support2
        jd -= (_wrenches(normal, p1) @ J) * self._support1
        d_dot = jd @ state.v  # m/s
        dt = self.timestep
        reach = np.abs(jd) @ self._a_max  # m/s², the most |d̈| the acceleration box gives
        a = self.cfg.braking * reach
        gap = np.maximum(d - self.d_s, 0.0)
        stop = np.sqrt(a * a * dt * dt + 2.0 * a * gap) - a * dt  # m/s, fastest approach still stoppable
        lower = (-stop - d_dot) / dt  # m/s², on J_d q̈
        inside = np.minimum(d, d + d_dot * self.cfg.lookahead) < self.d_i
        self._xi[~inside] = 0.0
        if inside.any():
            span = (d[inside] - self.d_s[inside]) / (self.d_i[inside] - self.d_s[inside])
            if self.cfg.damping > 0:
                xi = np.full(span.size, self.cfg.damping)
            else:
                xi = self._xi[inside]
                entering = xi == 0.0
                xi[entering] = automatic_damping(
                    -d_dot[inside][entering], span[entering], self.cfg.damping_offset
                )
                self._xi[inside] = xi
            damper = (-xi * np.maximum(span, 0.0) - d_dot[inside]) / dt
            lower[inside] = np.maximum(lower[inside], np.minimum(damper, a[inside]))
        # From a state the braking bound calls too fast (J_d changed within the step, or the pair came
        # in faster than it could see), brake as hard as the acceleration box allows; counted.
        saturated = lower > reach * _FULL
        self.saturated_rows = int(np.count_nonzero(saturated))
        self.saturated_total += self.saturated_rows
        np.minimum(lower, reach * _FULL, out=lower)
        lower[lower < -reach] = -INFINITY  # cannot bind: no bound at all
        return ConstraintRows(matrix=jd, row_lower=lower, row_upper=self._upper)
