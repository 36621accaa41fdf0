"""``self_collision``: velocity damper on the distance of each self-collision pair (coal).

For a pair at distance d with witness points p₁, p₂ and normal n (from body 1 to body 2),
ḋ = nᵀ(J_{p₂} − J_{p₁}) q̇ =: J_d q̇. Within the interaction distance d_i the constraint is

    ḋ + J_d q̈ dt ≥ −ξ (d − d_s)/(d_i − d_s),

(the J̇q̇ term of d̈ is neglected, as in mc_rtc; n is coal's normal, from body 1 to body 2).
ξ = 0 selects automatic damping: when the pair
enters d_i, ξ = −ḋ (d_i − d_s)/(d − d_s) + offset, so the damper is satisfied on entry and the
approach speed then decays with the distance. Inside d_s a pair may not come closer (ḋ⁺ ≥ 0).
Rows exist only for pairs closer than d_i.
"""

from __future__ import annotations

from typing import Annotated

import coal
import numpy as np
import pinocchio as pin
from pydantic import Field

from taskqp.constraints.base import INFINITY, Constraint, ConstraintConfig, ConstraintRows, automatic_damping
from taskqp.errors import ConfigError
from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState

Positive = Annotated[float, Field(gt=0)]


class SelfCollisionConfig(ConstraintConfig):
    interaction_distance: Positive = 0.05  # m, d_i, for pairs that do not set their own
    safety_distance: Annotated[float, Field(ge=0)] = 0.01  # m, d_s, likewise
    # m added to every pair's d_i and d_s, module-given ones included: clearance for a robot that
    # lags its command (Pepper's arm is several degrees, i.e. centimetres, behind q_d).
    margin: Annotated[float, Field(ge=0)] = 0.0
    damping: Annotated[float, Field(ge=0)] = 0.0  # ξ (m/s, multiplies a ratio of distances); 0: automatic
    damping_offset: Annotated[float, Field(ge=0)] = 0.1  # m/s added to automatic ξ (mc_rtc default)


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
    """One row per geometry pair of the robot module's self-collision pairs that is within reach."""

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
        self.distances = np.full(n, np.inf)  # m, last computed, for logs and tests
        self._xi = np.zeros(n)
        self._results: list[coal.DistanceResult] = []
        self._results_of: object = None
        self._upper = np.full(n, INFINITY)

    def reset(self, state: RobotState) -> None:
        self._xi[:] = 0.0

    def update(self, state: RobotState) -> ConstraintRows:
        """Rows for the pairs within their interaction distance, vectorised over pairs."""
        geom, gdata = state.geometry()
        pin.computeDistances(geom, gdata)
        if self._results_of is not gdata:  # wrapping each result costs µs: keep the wrappers
            self._results = [gdata.distanceResults[p.geometry_pair_index] for p in self.pairs]
            self._results_of = gdata
        self.distances[:] = [r.min_distance for r in self._results]
        inside = self.distances < self.d_i
        self._xi[~inside] = 0.0
        active = np.flatnonzero(inside)
        if active.size == 0:
            return ConstraintRows(
                matrix=np.zeros((0, self.robot.nv)), row_lower=np.zeros(0), row_upper=np.zeros(0)
            )
        results = [self._results[k] for k in active]
        normal = np.array([r.normal for r in results])  # (k, 3), from body 1 to body 2
        p1 = np.array([r.getNearestPoint1() for r in results])  # (k, 3), world
        p2 = np.array([r.getNearestPoint2() for r in results])
        # With a WORLD spatial Jacobian (v₀, ω): v_p = v₀ + ω × p, so nᵀ v_p = [n, p × n]ᵀ (v₀, ω).
        J = state.data.J
        jd = (_wrenches(normal, p2) @ J) * self._support2[active]
        jd -= (_wrenches(normal, p1) @ J) * self._support1[active]
        d_dot = jd @ state.v  # m/s
        d_s, d_i = self.d_s[active], self.d_i[active]
        span = (self.distances[active] - d_s) / (d_i - d_s)
        if self.cfg.damping > 0:
            xi = np.full(active.size, self.cfg.damping)
        else:
            xi = self._xi[active]
            entering = xi == 0.0
            xi[entering] = automatic_damping(-d_dot[entering], span[entering], self.cfg.damping_offset)
            self._xi[active] = xi
        # Inside d_s the pair is held (ḋ⁺ ≥ 0), not pushed apart: several pairs demanding separation
        # within one step, under acceleration limits, make the QP infeasible; the tasks move it out.
        lower = (-xi * np.maximum(span, 0.0) - d_dot) / self.timestep
        return ConstraintRows(matrix=jd, row_lower=lower, row_upper=self._upper[: active.size])
