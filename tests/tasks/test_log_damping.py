"""Orientation and transform errors follow ë = −K e − D ė from a 2.5 rad error with the arm already
moving across it: the damping needs ė through the log map (Jlog), which is I only at e = 0.

Measured on a fresh state at the commanded q_d each step, against the closed form of the critically
damped response. Without Jlog (J = the body Jacobian), the error left that response by 25 mrad."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.robot.state import RobotState
from tests.conftest import robot

K = 25.0  # 1/s², so D = 2√K = 10 1/s
DT = 0.0005  # s: the semi-implicit Euler integrator's own error is what remains (~1 mrad)


@pytest.mark.parametrize("kind", ["orientation", "transform"])
def test_large_error_follows_the_damped_response(kind: str) -> None:
    model = robot("panda")
    config = ControllerConfig.model_validate(
        {
            "robot": "panda",
            "timestep": DT,
            "tasks": [{"type": kind, "name": "hand", "frame": "panda_hand", "stiffness": K}],
        }
    )
    ctrl = Controller(config, robot=model)
    ctrl.start()
    frame = model.frame_id("panda_hand")
    start = ctrl.state.frame_placement(frame).copy()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    target = start.copy()
    target.rotation = start.rotation @ pin.exp3(-2.5 * axis)  # 2.5 rad away
    if kind == "transform":
        target.translation = start.translation + np.array([0.1, 0.05, -0.1])  # m
    ctrl.tasks["hand"].set_target(target)  # type: ignore[attr-defined]
    state = RobotState(model)

    def error(q: np.ndarray) -> np.ndarray:
        state.update(q, np.zeros(model.nv))
        pose = target.actInv(state.frame_placement(frame))
        return pin.log3(pose.rotation) if kind == "orientation" else pin.log6(pose).vector

    # The arm already moves, mostly across the error's direction (rad/s).
    ctrl.qdot_d[:] = [1.0, -0.8, 1.2, 0.6, -1.0, 0.8, 1.2]
    e0 = error(ctrl.q_d)
    h = 1e-7
    edot0 = (error(ctrl.q_d + h * ctrl.qdot_d) - error(ctrl.q_d - h * ctrl.qdot_d)) / (2 * h)
    w = np.sqrt(K)
    worst = 0.0
    for k in range(round(1.2 / DT)):
        ctrl.step()
        t = (k + 1) * DT
        ideal = (e0 + (edot0 + w * e0) * t) * np.exp(-w * t)  # critically damped, from (e0, ė0)
        worst = max(worst, float(np.max(np.abs(error(ctrl.q_d) - ideal))))
    assert ctrl.solver_failures == 0
    assert np.linalg.norm(e0) > 2.4 and np.linalg.norm(edot0 - np.dot(edot0, e0) * e0 / e0 @ e0) > 0.5
    assert worst < 3e-3, worst  # rad (and m for transform's linear part); 25e-3 without Jlog
