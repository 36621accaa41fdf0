"""self_collision's compiled rows against a plain numpy reference (the vectorised implementation it
replaced), step by step along random motions that bring pairs into their zones."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp.constraints.base import INFINITY, MIN_DAMPER_SPAN
from taskqp.constraints.self_collision import SelfCollision
from taskqp.robot.state import RobotState
from tests.conftest import robot

FULL = 1.0 - 1e-9


def supports(c: SelfCollision) -> tuple[np.ndarray, np.ndarray]:
    """(pairs, nv) each: 1 where a joint moves the pair's body 1, resp. body 2 (WORLD Jacobian columns)."""
    model, geom = c.robot.model, c.robot.geometry_model
    out = np.zeros((2, len(c.pairs), c.robot.nv))
    for k, pair in enumerate(c.pairs):
        cp = geom.collisionPairs[pair.geometry_pair_index]
        for side, index in enumerate((cp.first, cp.second)):
            for j in model.supports[geom.geometryObjects[index].parentJoint][1:]:
                out[side, k, model.joints[j].idx_v] = 1.0
    return out[0], out[1]


def reference(c: SelfCollision, state: RobotState, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(J_d, lower, saturated, pairs in their zone) from the distance results the constraint just computed:
    nᵀ(J_{p₂} − J_{p₁}) with each witness point on its own body."""
    _, gdata = state.geometry()
    results = [gdata.distanceResults[p.geometry_pair_index] for p in c.pairs]
    d = np.array([r.min_distance for r in results])
    normal = np.array([r.normal for r in results])
    rows = []
    support1, support2 = supports(c)
    for points, support in (
        (np.array([r.getNearestPoint2() for r in results]), support2),
        (np.array([r.getNearestPoint1() for r in results]), support1),
    ):
        w = np.hstack([normal, np.cross(points, normal)])
        rows.append((w @ state.data.J) * support)
    jd = rows[0] - rows[1]
    d_dot = jd @ state.v
    dt, cfg = c.timestep, c.cfg
    reach = np.abs(jd) @ c._a_max
    a = cfg.braking * reach
    stop = np.sqrt(a * a * dt * dt + 2.0 * a * np.maximum(d - c.d_s, 0.0)) - a * dt
    lower = (-stop - d_dot) / dt
    inside = np.minimum(d, d + d_dot * cfg.lookahead) < c.d_i
    xi[~inside] = 0.0
    span = (d - c.d_s) / (c.d_i - c.d_s)
    if cfg.damping > 0:
        gain = np.full(d.size, cfg.damping)
    else:
        entering = inside & (xi == 0.0)
        xi[entering] = (np.maximum(-d_dot, 0.0) / np.maximum(span, MIN_DAMPER_SPAN) + cfg.damping_offset)[
            entering
        ]
        gain = xi
    damper = (-gain * np.maximum(span, 0.0) - d_dot) / dt
    lower = np.where(inside, np.maximum(lower, np.minimum(damper, a)), lower)
    saturated = int(np.count_nonzero(lower > reach * FULL))
    lower = np.minimum(lower, reach * FULL)
    lower[lower < -reach] = -INFINITY
    return jd, lower, saturated, int(np.count_nonzero(inside))


@pytest.mark.parametrize("robot_name", ["pepper", "talos"])
@pytest.mark.parametrize("params", [{}, {"damping": 0.5, "interaction_distance": 0.08}])
def test_rows_match_the_numpy_reference(robot_name: str, params: dict) -> None:
    model = robot(robot_name)
    constraint = SelfCollision(SelfCollision.Config(type="self_collision", **params), model, 0.012)
    state = RobotState(model)
    xi = np.zeros(len(constraint.pairs))
    rng = np.random.default_rng(11)
    zone_steps = bound_steps = 0
    for step in range(150):
        if step % 30 == 0:  # a configuration with a pair near or inside its zone
            for _ in range(2000):
                q = model.random_configuration(rng, margin=0.05)
                state.update(q, np.zeros(model.nv))
                constraint.update(state)
                if np.any(constraint.distances < 1.5 * constraint.d_i):
                    break
            xi[:] = constraint._xi
        v = rng.normal(0.0, 4.0, model.nv)  # rad/s: fast enough for some rows to bind
        q = q + v * 0.012
        state.update(q, v)
        rows = constraint.update(state)
        jd, lower, saturated, in_zone = reference(constraint, state, xi)
        np.testing.assert_allclose(rows.matrix, jd, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(rows.row_lower, lower, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(constraint._xi, xi, rtol=1e-9, atol=1e-12)
        assert constraint.saturated_rows == saturated
        zone_steps += int(in_zone > 0)
        bound_steps += int(np.any(lower > -INFINITY))
    assert zone_steps > 10 and bound_steps > 10  # damper zones and binding rows were really visited
