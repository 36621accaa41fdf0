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

import math
from typing import Annotated

import numba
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


@numba.njit(
    "int64(" + "f8[:], " + "f8[:, :], " * 4 + "f8[:], " * 4 + "f8, " * 5 + "f8[:], f8[:, :], f8[:])",
    cache=True,
)
def _rows(
    d: np.ndarray,
    normal: np.ndarray,
    p1: np.ndarray,
    J: np.ndarray,
    support: np.ndarray,
    v: np.ndarray,
    a_max: np.ndarray,
    d_i: np.ndarray,
    d_s: np.ndarray,
    dt: float,
    braking: float,
    lookahead: float,
    damping: float,
    offset: float,
    xi: np.ndarray,
    jd: np.ndarray,
    lower: np.ndarray,
) -> int:
    """Each pair's row J_d (into ``jd``) and lower bound (into ``lower``, m/s²); returns how many were
    saturated. Compiled, one pass per pair: the same in numpy is ~30 calls on (pairs, nv) arrays.

    With a WORLD spatial Jacobian (v₀, ω): v_p = v₀ + ω × p, so nᵀ v_p = [n, p × n]ᵀ (v₀, ω), the same
    row for both witness points (coal defines n = (p₂ − p₁)/d, so p₂ × n = p₁ × n): J_d's column j is
    [n, p₁ × n]ᵀ J_j times ``support[k, j]`` (+1 if joint j moves body 2 only, −1 body 1 only, else 0)."""
    saturated = 0
    w = np.empty(6)
    for k in range(d.shape[0]):
        w[0], w[1], w[2] = normal[k, 0], normal[k, 1], normal[k, 2]
        w[3] = p1[k, 1] * normal[k, 2] - p1[k, 2] * normal[k, 1]
        w[4] = p1[k, 2] * normal[k, 0] - p1[k, 0] * normal[k, 2]
        w[5] = p1[k, 0] * normal[k, 1] - p1[k, 1] * normal[k, 0]
        d_dot = 0.0  # m/s
        reach = 0.0  # m/s², the most |d̈| the acceleration box gives
        for j in range(J.shape[1]):
            value = 0.0
            if support[k, j] != 0.0:
                for r in range(6):
                    value += w[r] * J[r, j]
                value *= support[k, j]
            jd[k, j] = value
            d_dot += value * v[j]
            reach += abs(value) * a_max[j]
        a = braking * reach
        gap = max(d[k] - d_s[k], 0.0)
        stop = math.sqrt(a * a * dt * dt + 2.0 * a * gap) - a * dt  # m/s, fastest approach still stoppable
        bound = (-stop - d_dot) / dt
        if min(d[k], d[k] + d_dot * lookahead) < d_i[k]:  # in the (looked-ahead) zone: the damper
            span = (d[k] - d_s[k]) / (d_i[k] - d_s[k])
            if damping > 0.0:
                gain = damping
            else:
                if xi[k] == 0.0:  # entering: ξ is chosen once
                    xi[k] = automatic_damping(-d_dot, span, offset)
                gain = xi[k]
            damper = (-gain * max(span, 0.0) - d_dot) / dt
            bound = max(bound, min(damper, a))
        else:
            xi[k] = 0.0
        # From a state the braking bound calls too fast (J_d changed within the step, or the pair came
        # in faster than it could see), brake as hard as the acceleration box allows; counted.
        if bound > reach * _FULL:
            saturated += 1
            bound = reach * _FULL
        lower[k] = -INFINITY if bound < -reach else bound  # a row that cannot bind has no bound
    return saturated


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
        self._support = support[second] - support[first]  # (pairs, nv): ±1 where a joint moves one body
        self._a_max = robot.limits.acceleration  # rad/s², what the box gives at most
        self.distances = np.full(n, np.inf)  # m, last computed, for logs and tests
        self._xi = np.zeros(n)
        self._results: list = []  # the pairs' coal results, their normals (live views) and p₁ getters
        self._normals: list[np.ndarray] = []
        self._nearest: list = []
        self._results_of: object = None
        self._upper = np.full(n, INFINITY)
        self._jd, self._lower = np.zeros((n, robot.nv)), np.zeros(n)  # the rows, rewritten every step
        # The same arrays every step.
        self._given = ConstraintRows(matrix=self._jd, row_lower=self._lower, row_upper=self._upper)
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
            self._normals = [r.normal for r in self._results]  # views of coal's memory, updated in place
            self._nearest = [r.getNearestPoint1 for r in self._results]
            self._results_of = gdata
        d = self.distances
        d[:] = [r.min_distance for r in self._results]
        normal = np.array(self._normals)  # (k, 3), from body 1 to body 2
        p1 = np.array([nearest() for nearest in self._nearest])  # (k, 3), world, on body 1
        cfg = self.cfg
        self.saturated_rows = _rows(
            d,
            normal,
            p1,
            state.data.J,
            self._support,
            state.v,
            self._a_max,
            self.d_i,
            self.d_s,
            self.timestep,
            cfg.braking,
            cfg.lookahead,
            cfg.damping,
            cfg.damping_offset,
            self._xi,
            self._jd,
            self._lower,
        )
        self.saturated_total += self.saturated_rows
        return self._given
