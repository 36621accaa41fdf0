"""TaskQP's H and g, with the posture block kept between builds, equal Σ AᵢᵀAᵢ + λI and −Σ Aᵢᵀbᵢ."""

from __future__ import annotations

import numpy as np

from taskqp.robot.state import RobotState
from taskqp.solver.backends import SolverConfig
from taskqp.solver.qp import TaskQP
from taskqp.tasks.position import PositionTask
from taskqp.tasks.posture import PostureConfig, PostureTask
from tests.conftest import robot


def test_hessian_and_gradient_over_steps_and_weight_changes() -> None:
    model = robot("pepper")
    hand = PositionTask(PositionTask.Config(type="position", frame="l_wrist", weight=50.0), model)
    posture = PostureTask(PostureConfig(type="posture", weight=2.0), model)
    qp = TaskQP([hand, posture], [], model.nv, SolverConfig(regularization=1e-3))
    state = RobotState(model)
    rng = np.random.default_rng(4)
    for task in (hand, posture):
        task.reset(state)
    for step in range(12):
        if step in (4, 8):
            posture.weight = 0.1 * step  # a plugin re-weights the posture at run time
        state.update(model.random_configuration(rng), rng.normal(size=model.nv))
        p = qp.build(state)
        H = sum(t.A.T @ t.A for t in (hand, posture)) + 1e-3 * np.eye(model.nv)
        g = -sum(t.A.T @ t.b for t in (hand, posture))
        np.testing.assert_allclose(p.H, H, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(p.g, g, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.diag(posture.A), np.sqrt(posture.weight))
