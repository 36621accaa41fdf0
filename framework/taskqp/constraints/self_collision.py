"""``self_collision``: velocity damper on the distance of each self-collision pair (coal).

For a pair at distance d with witness points p₁, p₂ and normal n (from body 1 to body 2),
ḋ = nᵀ(J_{p₂} − J_{p₁}) q̇ =: J_d q̇. Within the interaction distance d_i the constraint is

    ḋ + J_d q̈ dt ≥ −ξ (d − d_s)/(d_i − d_s),

(the J̇q̇ term of d̈ is neglected, as in mc_rtc; n is coal's normal, from body 1 to body 2).
ξ = 0 selects automatic damping: when the pair
enters d_i, ξ = −ḋ (d_i − d_s)/(d − d_s) + offset, so the damper is satisfied on entry and the
approach speed then decays with the distance. Rows exist only for pairs closer than d_i.
"""

from __future__ import annotations

from typing import Annotated

import coal
import numpy as np
import pinocchio as pin
from pydantic import Field

from taskqp.constraints.base import INFINITY, Constraint, ConstraintConfig, ConstraintRows, automatic_damping
from taskqp.robot.model import RobotModel
from taskqp.robot.state import RobotState

Positive = Annotated[float, Field(gt=0)]


class SelfCollisionConfig(ConstraintConfig):
    interaction_distance: Positive = 0.05  # m, d_i, for pairs that do not set their own
    safety_distance: Annotated[float, Field(ge=0)] = 0.01  # m, d_s
    damping: Annotated[float, Field(ge=0)] = 0.0  # ξ (m/s, multiplies a ratio of distances); 0: automatic
    damping_offset: Annotated[float, Field(ge=0)] = 0.1  # m/s added to automatic ξ (mc_rtc default)


def _distance_wrench(normal: np.ndarray, point: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """w with wᵀ J = nᵀ J_point for a LOCAL_WORLD_ALIGNED joint Jacobian J taken at ``origin``:
    v_point = v + ω × r, so nᵀ v_point = nᵀ v + (r × n)ᵀ ω, with r = point − origin."""
    n0, n1, n2 = normal
    r0, r1, r2 = point - origin
    return np.array([n0, n1, n2, r1 * n2 - r2 * n1, r2 * n0 - r0 * n2, r0 * n1 - r1 * n0])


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
        self.d_i = np.array([p.interaction_distance or config.interaction_distance for p in self.pairs])
        self.d_s = np.array(
            [
                p.safety_distance if p.safety_distance is not None else config.safety_distance
                for p in self.pairs
            ]
        )
        if np.any(self.d_s >= self.d_i):
            from taskqp.errors import ConfigError

            raise ConfigError("safety_distance must be below interaction_distance", loc=("safety_distance",))
        cp = geom.collisionPairs
        self._joints = [
            (
                geom.geometryObjects[cp[p.geometry_pair_index].first].parentJoint,
                geom.geometryObjects[cp[p.geometry_pair_index].second].parentJoint,
            )
            for p in self.pairs
        ]
        self.distances = np.full(n, np.inf)  # m, last computed, for logs and tests
        self._xi = np.zeros(n)
        self._results: list[coal.DistanceResult] = []
        self._results_of: object = None
        self._matrix = np.zeros((n, robot.nv))
        self._lower = np.zeros(n)
        self._upper = np.full(n, INFINITY)

    def reset(self, state: RobotState) -> None:
        self._xi[:] = 0.0

    def _distance_jacobian(self, state: RobotState, k: int, result: coal.DistanceResult) -> np.ndarray:
        """J_d (nv,) with ḋ = J_d q̇ for pair k, from its witness points and normal."""
        normal = np.asarray(result.normal)
        row = np.zeros(self.robot.nv)
        for joint, point, sign in (
            (self._joints[k][1], result.getNearestPoint2(), 1.0),
            (self._joints[k][0], result.getNearestPoint1(), -1.0),
        ):
            if joint == 0:  # the fixed base does not move
                continue
            wrench = _distance_wrench(normal, np.asarray(point), state.data.oMi[joint].translation)
            row += sign * (wrench @ state.joint_jacobian(joint))
        return row

    def update(self, state: RobotState) -> ConstraintRows:
        geom, gdata = state.geometry()
        pin.computeDistances(geom, gdata)
        if self._results_of is not gdata:  # wrapping each result costs µs: keep the wrappers
            self._results = [gdata.distanceResults[p.geometry_pair_index] for p in self.pairs]
            self._results_of = gdata
        self.distances[:] = [r.min_distance for r in self._results]
        inside = self.distances < self.d_i
        self._xi[~inside] = 0.0
        rows = 0
        for k in np.flatnonzero(inside):
            d = self.distances[k]
            jd = self._distance_jacobian(state, int(k), self._results[k])
            d_dot = float(jd @ state.v)
            span = (d - self.d_s[k]) / (self.d_i[k] - self.d_s[k])
            if self.cfg.damping > 0:
                xi = self.cfg.damping
            else:
                if self._xi[k] == 0.0:
                    self._xi[k] = automatic_damping(np.array(-d_dot), np.array(span), self.cfg.damping_offset)
                xi = self._xi[k]
            self._matrix[rows] = jd
            self._lower[rows] = (-xi * span - d_dot) / self.timestep
            rows += 1
        return ConstraintRows(
            matrix=self._matrix[:rows], row_lower=self._lower[:rows], row_upper=self._upper[:rows]
        )
