"""joint_limits: contract kit, and 10,000 steps of random posture targets never leave the limits."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.testing import check_constraint
from tests.conftest import robot


@pytest.mark.parametrize("robot_name", ["pepper", "panda", "talos"])
@pytest.mark.parametrize("params", [{}, {"torque": True}, {"damping": 2.0, "interaction_distance": 0.2}])
def test_contract(robot_name: str, params: dict) -> None:
    check_constraint("joint_limits", params, robot(robot_name))


@pytest.mark.parametrize("robot_name", ["pepper", "panda"])
def test_random_targets_never_exceed_limits(robot_name: str) -> None:
    """Targets drawn up to and beyond the limits, stiff posture task: q, q̇, q̈ stay within 1e-6."""
    model = robot(robot_name)
    config = ControllerConfig.model_validate(
        {
            "robot": robot_name,
            "timestep": 0.01,
            "tasks": [{"type": "posture", "stiffness": 400.0}],
            "constraints": [{"type": "joint_limits"}],
        }
    )
    ctrl = Controller(config, robot=model)
    ctrl.start()
    rng = np.random.default_rng(7)
    lim = model.limits
    span = lim.upper - lim.lower
    worst = {"q": 0.0, "qdot": 0.0, "qddot": 0.0}
    touched = 0
    for step in range(10_000):
        if step % 50 == 0:  # targets up to 20 % of the range past each limit
            ctrl.tasks["posture"].set_target(rng.uniform(lim.lower - 0.2 * span, lim.upper + 0.2 * span))
        ctrl.step()
        worst["q"] = max(worst["q"], np.max(ctrl.q_d - lim.upper), np.max(lim.lower - ctrl.q_d))
        worst["qdot"] = max(worst["qdot"], np.max(np.abs(ctrl.qdot_d) - lim.velocity))
        worst["qddot"] = max(worst["qddot"], np.max(np.abs(ctrl.qddot_d) - lim.acceleration))
        touched += int(np.any(np.minimum(ctrl.q_d - lim.lower, lim.upper - ctrl.q_d) < 0.02 * span))
    assert ctrl.solver_failures == 0
    assert worst["q"] <= 1e-6, worst
    assert worst["qdot"] <= 1e-6, worst
    assert worst["qddot"] <= 1e-6, worst
    assert touched > 1000, "the targets should have driven joints close to their limits"


def test_torque_limits_hold_and_bind() -> None:
    """With torque limits, the τ_d the interface receives stays within the effort limits, and a lowered
    LShoulderPitch effort really limits the motion. (τ_d was once RNEA at the integrated state, not at
    the state the rows were built at: it went 0.125 N·m past the lowered 2.5 N·m here.)"""
    from taskqp.interfaces.base import Command
    from taskqp.robot.model import RobotModel
    from taskqp.robot.module import LimitOverride, load_robot_module

    module = load_robot_module("pepper")
    weak = {**module.limits, "LShoulderPitch": LimitOverride(effort=2.5)}  # N·m, URDF: 5.428
    model = RobotModel(module.model_copy(update={"limits": weak}))
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": 0.012,
            "tasks": [{"type": "posture", "stiffness": 400.0, "target": {"LShoulderPitch": -1.5}}],
            "constraints": [{"type": "joint_limits", "torque": True}],
        }
    )
    ctrl = Controller(config, robot=model)
    sent: list[Command] = []
    write = ctrl.interface.write

    def record(command: Command) -> None:  # what the interface receives, then the real write
        sent.append(command)
        write(command)

    ctrl.interface.write = record  # type: ignore[method-assign]
    ctrl.start()
    relaxed = 0
    for _ in range(300):
        ctrl.step()
        relaxed += ctrl.qp.relaxed_rows
    assert ctrl.solver_failures == 0 and relaxed == 0
    assert len(sent) == 300
    tau = np.array([c.tau for c in sent])
    over = np.abs(tau) - model.limits.effort
    worst = float(np.max(over))
    assert worst <= 1e-6, (worst, int(np.argmax(np.max(over, axis=1))))
    shoulder = model.joint_index("LShoulderPitch")
    assert np.max(np.abs(tau[:, shoulder])) > 2.5 - 0.05, "the lowered effort limit should have been reached"
