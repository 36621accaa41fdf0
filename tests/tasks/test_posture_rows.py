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
