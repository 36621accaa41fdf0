"""Task.update's compiled law against the formula in numpy, with and without ``joints``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskqp.robot.state import RobotState
from taskqp.tasks.frame import PositionTargetConfig
from taskqp.tasks.position import PositionTask
from tests.conftest import robot


@pytest.mark.parametrize("joints", [None, ["LShoulderPitch", "LElbowRoll", "HipPitch"]])
def test_rows_equal_the_formula(joints: list[str] | None) -> None:
    model = robot("pepper")
    config = PositionTargetConfig(
        type="position", frame="l_wrist", weight=4.0, stiffness=30.0, joints=joints, dim_weight=[1, 2, 0.5]
    )
    task = PositionTask(config, model)
    state = RobotState(model)
    rng = np.random.default_rng(7)
    for step in range(20):
        if step == 10:  # changed at run time, as a plugin may
            task.weight, task.stiffness, task.damping = 0.5, 12.0, 3.0
        state.update(model.random_configuration(rng), rng.normal(size=model.nv))
        task.ref_velocity[:], task.ref_acceleration[:] = rng.normal(size=3), rng.normal(size=3)
        task.compute(state)
        J, e, drift = task.jacobian.copy(), task.error.copy(), task.jdot_qdot.copy()
        task.update(state)
        e_dot = J @ state.v - task.ref_velocity  # the full J, before the rows are masked
        if joints is not None:
            J[:, ~task.selection] = 0.0
        desired = -task.stiffness * e - task.damping * e_dot + task.ref_acceleration
        scale = math.sqrt(task.weight) * task.dim_weight
        np.testing.assert_allclose(task.error_velocity, e_dot, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(task.desired_acceleration, desired, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(task.jacobian, J, rtol=0, atol=0)
        np.testing.assert_allclose(task.A, scale[:, None] * J, rtol=1e-15, atol=0)
        np.testing.assert_allclose(task.b, scale * (desired - drift), rtol=1e-12, atol=1e-12)
        assert task.error_norm() == pytest.approx(np.linalg.norm(e), rel=1e-15)
