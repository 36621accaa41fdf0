"""posture's own update (constant J, compiled law) gives the rows of the generic Task.update."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp.robot.state import RobotState
from taskqp.tasks.base import Task
from taskqp.tasks.posture import PostureConfig, PostureTask
from tests.conftest import robot


@pytest.mark.parametrize(
    "params",
    [
        {},
        {
            "joints": ["LShoulderPitch", "LElbowRoll", "HeadYaw"],
            "weight": 3.0,
            "stiffness": 40.0,
            "damping": 1.5,
        },
    ],
)
def test_rows_equal_the_generic_update(params: dict) -> None:
    model = robot("pepper")
    config = PostureConfig(type="posture", **params)
    fast, generic = PostureTask(config, model), PostureTask(config, model)
    state = RobotState(model)
    rng = np.random.default_rng(5)
    dim_weight, target = rng.uniform(0.5, 2.0, model.nv), model.random_configuration(rng)
    for task in (fast, generic):
        task.dim_weight = dim_weight.copy()
        task.target[:] = target
    for step in range(30):
        if step == 10:  # a plugin changes the weight and the gains at run time
            for task in (fast, generic):
                task.weight, task.stiffness = 0.25, 7.0
        ref_v, ref_a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        for task in (fast, generic):
            task.ref_velocity[:], task.ref_acceleration[:] = ref_v, ref_a
        state.update(model.random_configuration(rng), rng.normal(size=model.nv))
        fast.update(state)
        Task.update(generic, state)
        for name in ("A", "b", "error", "error_velocity", "desired_acceleration"):
            np.testing.assert_allclose(
                getattr(fast, name), getattr(generic, name), rtol=1e-13, atol=1e-13, err_msg=name
            )


def test_an_override_with_its_own_stiffness_uses_it_on_its_joints_only() -> None:
    """override(..., stiffness=k): a* = −k e − 2√k ė on the overridden joints, the task's law elsewhere,
    and the task's again once released."""
    model = robot("pepper")
    task = PostureTask(PostureConfig(type="posture", stiffness=10.0), model)
    state = RobotState(model)
    rng = np.random.default_rng(2)
    state.update(model.random_configuration(rng), rng.normal(size=model.nv))
    held = np.array([model.joint_index("LShoulderRoll"), model.joint_index("LElbowRoll")])
    values = rng.normal(size=2)
    task.override(held, values, 1.0, stiffness=400.0)
    task.update(state)
    error, rate = state.q - task.tracked(), state.v
    expected = -10.0 * error - 2.0 * np.sqrt(10.0) * rate
    expected[held] = -400.0 * error[held] - 40.0 * rate[held]
    np.testing.assert_allclose(task.desired_acceleration, expected, rtol=1e-13, atol=1e-12)
    task.override(held, values, 0.25, stiffness=400.0)  # blending back: the gains mix as the target
    task.update(state)
    error = state.q - task.tracked()
    k, d = 0.25 * 400.0 + 0.75 * 10.0, 0.25 * 40.0 + 0.75 * 2.0 * np.sqrt(10.0)
    np.testing.assert_allclose(
        task.desired_acceleration[held], -k * error[held] - d * rate[held], rtol=1e-13, atol=1e-12
    )
    task.override(held, values, 1.0)  # no stiffness: the task's own
    task.update(state)
    error = state.q - task.tracked()
    np.testing.assert_allclose(
        task.desired_acceleration[held], -10.0 * error[held] - 2.0 * np.sqrt(10.0) * rate[held], rtol=1e-13
    )
    task.override(held, values, 1.0, stiffness=400.0)
    task.release(held)
    task.update(state)
    error = state.q - task.tracked()
    np.testing.assert_allclose(
        task.desired_acceleration, -10.0 * error - 2.0 * np.sqrt(10.0) * rate, rtol=1e-13, atol=1e-12
    )
