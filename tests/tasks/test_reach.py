"""A position task reaches a reachable target within 1 mm (panda and pepper, kinematic robot)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from tests.conftest import robot

CASES = {"panda": ("panda_hand", 0.005), "pepper": ("l_wrist", 0.012)}


@pytest.mark.parametrize("robot_name", sorted(CASES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_position_task_reaches(robot_name: str, seed: int) -> None:
    frame, dt = CASES[robot_name]
    model = robot(robot_name)
    # A reachable target: the frame's position at a random collision-free-ish configuration near default.
    rng = np.random.default_rng(seed)
    q_goal = np.clip(
        model.default_q + rng.uniform(-0.3, 0.3, model.nv), model.limits.lower, model.limits.upper
    )
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q_goal)
    target = data.oMf[model.frame_id(frame)].translation.copy()
    config = ControllerConfig.model_validate(
        {
            "robot": robot_name,
            "timestep": dt,
            "tasks": [
                {
                    "type": "position",
                    "name": "reach",
                    "frame": frame,
                    "position": target.tolist(),
                    "stiffness": 50.0,
                    "weight": 100.0,
                },
                {"type": "posture", "stiffness": 1.0, "weight": 1e-3},
            ],
            "constraints": [{"type": "joint_limits"}],
        }
    )
    ctrl = Controller(config, robot=model)
    ctrl.start()
    start_error = np.linalg.norm(ctrl.state.frame_placement(model.frame_id(frame)).translation - target)
    for _ in range(int(4.0 / dt)):
        ctrl.step()
    ctrl.state.update(ctrl.q_d, ctrl.qdot_d)
    final = np.linalg.norm(ctrl.state.frame_placement(model.frame_id(frame)).translation - target)
    assert start_error > 0.02, "target too close to the start to prove anything"
    assert final < 1e-3, f"{final * 1e3:.3f} mm from the target"
    assert ctrl.solver_failures == 0
