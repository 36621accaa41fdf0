"""joint_limits' compiled bounds against a plain numpy reference (the vectorised implementation it
replaced), step by step along random trajectories that enter and leave the damper zones."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp.constraints.base import MIN_DAMPER_SPAN
from taskqp.constraints.joint_limits import JointLimits
from taskqp.robot.state import RobotState
from tests.conftest import robot


class Reference:
    """The same bounds in numpy over (2, nv) arrays, side 0 toward the upper limit."""

    def __init__(self, c: JointLimits) -> None:
        lim = c.robot.limits
        self.c = c
        self.sign = np.array([[1.0], [-1.0]])
        self.limits = np.stack([lim.upper, -lim.lower])
        self.xi = np.zeros((2, c.robot.nv))

    def bounds(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, cfg, dt = self.c, self.c.cfg, self.c.timestep
        d = np.maximum(self.limits - self.sign * q, 0.0)
        approach = self.sign * v
        a = np.broadcast_to(c.a_max, d.shape)
        hard = np.minimum(np.sqrt(2.0 * a * d + (a * dt) ** 2) - a * dt, c.v_max)
        damped = hard.copy()
        inside = d < c.d_i
        span = (d - c.d_s) / (c.d_i - c.d_s)
        if cfg.damping > 0:
            xi = np.full_like(d, cfg.damping)
        else:
            entering = inside & (self.xi == 0.0)
            auto = np.maximum(approach, 0.0) / np.maximum(span, MIN_DAMPER_SPAN) + cfg.damping_offset
            self.xi[entering] = auto[entering]
            self.xi[~inside] = 0.0
            xi = self.xi
        damped = np.minimum(damped, np.where(inside, xi * span, np.inf))
        hard_acc = np.clip((hard - approach) / dt, -a, a)
        damped_acc = (damped - approach) / dt
        lo = -hard_acc[1]
        hi = np.maximum(hard_acc[0], lo)
        lower = np.minimum(np.maximum(-damped_acc[1], lo), hi)
        upper = np.maximum(np.minimum(damped_acc[0], hi), lower)
        return lower, upper


@pytest.mark.parametrize("robot_name", ["pepper", "talos"])
@pytest.mark.parametrize(
    "params",
    [{}, {"damping": 2.0, "interaction_distance": 0.2}, {"velocity": False, "acceleration": False}],
)
def test_bounds_match_the_numpy_reference(robot_name: str, params: dict) -> None:
    model = robot(robot_name)
    constraint = JointLimits(JointLimits.Config(type="joint_limits", **params), model, 0.01)
    reference = Reference(constraint)
    state = RobotState(model)
    lim = model.limits
    span = lim.upper - lim.lower
    rng = np.random.default_rng(3)
    q = model.default_q.copy()
    v = np.zeros(model.nv)
    inside_steps = 0
    for step in range(400):
        if step % 40 == 0:  # jump near, onto or past a limit, at speed
            q = rng.uniform(lim.lower - 0.05 * span, lim.upper + 0.05 * span)
            v = rng.normal(0.0, 2.0, model.nv)
        v = v + rng.normal(0.0, 0.3, model.nv)
        q = q + v * 0.01
        state.update(q, v)
        rows = constraint.update(state)
        lower, upper = reference.bounds(q, v)
        np.testing.assert_allclose(rows.lower, lower, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(rows.upper, upper, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(constraint._xi, reference.xi)
        inside_steps += int(np.any(np.minimum(q - lim.lower, lim.upper - q) < constraint.d_i))
    assert inside_steps > 100  # the damper zones were really visited
