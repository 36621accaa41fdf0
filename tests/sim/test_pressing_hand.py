"""A touch with ``stiffness`` is a hand pressing in: the force falls as the link yields, and is gone
once the link has moved away by more than the hand presses in."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taskqp.robot.module import load_robot_module
from taskqp.sim.config import SimConfig
from taskqp.sim.robot import SimRobot
from taskqp.sim.scenario import Scenario, Touch

CONFIG = SimConfig.load(Path(__file__).resolve().parents[2] / "etc" / "sim" / "pepper.yaml")
FORCE = (0.0, 10.0, 0.0)  # N, outward across the left forearm (as push_left_forearm.yaml)


def run(touch: Touch, command: dict[str, float] | None = None, until: float = 1.4) -> tuple[SimRobot, list]:
    robot = SimRobot(load_robot_module("pepper"), CONFIG, scenario=Scenario(touches=[touch]))
    q = robot.default_q.copy()
    truths = []
    while robot.time < until - 1e-9:
        if command and robot.time >= 0.8:
            for joint, value in command.items():
                q[robot.joint_names.index(joint)] = value
        robot.step(q)
        truths.append(robot.truth())
    return robot, truths


def test_a_pressing_hand_pushes_less_than_a_pure_force_and_lets_go() -> None:
    pure = Touch(link="LForeArm", point=(0.06, 0, 0), force=FORCE, onset=0.2, duration=1.2)
    hand = pure.model_copy(update={"stiffness": 400.0})  # presses in by 10 N / 400 N/m = 25 mm
    _, forces = run(pure)
    robot, pressed = run(hand)
    applied = [np.linalg.norm(t.external.get("LForeArm", np.zeros(6))[:3]) for t in pressed]
    full = [np.linalg.norm(t.external.get("LForeArm", np.zeros(6))[:3]) for t in forces]
    assert max(full) == np.float64(10.0)  # the pure force is the scripted one
    # the arm (soft: ~7° per 10 N) yields, so the hand's force settles below 10 N but well above 0
    settled = np.mean(applied[60:100])  # 0.9–1.4 s
    assert 2.0 < settled < 9.5, settled
    direction = np.asarray(pressed[90].external["LForeArm"][:3]) / applied[90]
    np.testing.assert_allclose(direction, (0, 1, 0), atol=1e-12)  # along the scripted direction
    # the arm opening away (+y) by far more than 25 mm: the hand no longer reaches it
    _, away = run(hand, {"LShoulderRoll": robot.default_q[robot.joint_names.index("LShoulderRoll")] + 0.6})
    assert np.linalg.norm(away[-1].external.get("LForeArm", np.zeros(6))[:3]) == 0.0
