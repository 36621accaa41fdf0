"""Every built-in task passes the contract kit (finite-difference J, J̇q̇ and rows, at e = 0 and e ≠ 0,
with and without ``joints``) on pepper, panda, talos; and the kit fails tasks broken on purpose."""

from __future__ import annotations

import pytest

from taskqp.robot.state import LOCAL, RobotState
from taskqp.tasks.base import Task
from taskqp.tasks.com import CoMTask
from taskqp.tasks.orientation import OrientationTask
from taskqp.tasks.position import PositionTask
from taskqp.tasks.posture import PostureTask
from taskqp.tasks.transform import TransformTask
from taskqp.testing import check_task
from tests.conftest import robot

HAND = {"pepper": "l_wrist", "panda": "panda_hand", "talos": "gripper_left_base_link"}
# Some of the joints that move the hand, and one that does not (so a masked column must stay zero).
ARM = {
    "pepper": ["HipPitch", "LShoulderPitch", "LElbowRoll", "LWristYaw", "RElbowRoll"],
    "panda": ["panda_joint2", "panda_joint4", "panda_joint6"],
    "talos": ["torso_1_joint", "arm_left_2_joint", "arm_left_4_joint", "arm_right_1_joint"],
}
CASES = [
    ("posture", {}),
    ("posture", {"target": {}, "joints": None, "stiffness": 4.0, "damping": 1.0}),
    ("posture", {"joints": "ARM", "stiffness": 9.0}),
    ("position", {"frame": "HAND"}),
    ("position", {"frame": "HAND", "joints": "ARM"}),
    ("orientation", {"frame": "HAND"}),
    ("orientation", {"frame": "HAND", "joints": "ARM", "rpy": [3.0, 0.0, 0.0]}),
    ("transform", {"frame": "HAND", "dim_weight": [1, 1, 1, 0.5, 0.5, 0.5], "weight": 3.0}),
    ("transform", {"frame": "HAND", "joints": "ARM", "stiffness": 100.0, "position": [0.3, 0.0, 0.5]}),
    ("com", {}),
    ("com", {"joints": "ARM", "target": [0.0, 0.0, 0.5]}),
]


def _params(robot_name: str, params: dict) -> dict:
    named = {"HAND": HAND[robot_name], "ARM": ARM[robot_name]}
    return {k: named.get(v, v) if isinstance(v, str) else v for k, v in params.items()}


@pytest.mark.parametrize("robot_name", ["pepper", "panda", "talos"])
@pytest.mark.parametrize(("type_name", "params"), CASES)
def test_task_contract(robot_name: str, type_name: str, params: dict) -> None:
    largest = check_task(type_name, _params(robot_name, params), robot(robot_name), samples=4)
    if type_name in ("orientation", "transform"):
        assert largest > 2.0, "the kit should have checked J at large rotations (rad)"


class OrientationWithoutJlog(OrientationTask):
    """The orientation task as it was: ė taken as the body angular velocity, J = J_ω, right at e = 0 only."""

    def compute(self, state: RobotState) -> None:
        super().compute(state)
        self.jacobian[:] = state.frame_jacobian(self.frame_id, LOCAL)[3:]
        self.jdot_qdot[:] = state.frame_drift(self.frame_id, LOCAL)[3:]


class TransformWithoutJlog(TransformTask):
    def compute(self, state: RobotState) -> None:
        super().compute(state)
        self.jacobian[:] = state.frame_jacobian(self.frame_id, LOCAL)
        self.jdot_qdot[:] = state.frame_drift(self.frame_id, LOCAL)


class WrongDrift(CoMTask):
    def compute(self, state: RobotState) -> None:
        super().compute(state)
        self.jdot_qdot[:] = 0.0


class WrongSign(PositionTask):
    def compute(self, state: RobotState) -> None:
        super().compute(state)
        self.jacobian[:, 0] *= -1.0


class IgnoresJoints(PositionTask):
    """Gives the full J although ``joints`` restricts it."""

    def update(self, state: RobotState) -> None:
        super().update(state)
        self.compute(state)


class MaskedDamping(PostureTask):
    """Damps only the selected joints' part of ė (the base class did so once)."""

    def update(self, state: RobotState) -> None:
        super().update(state)
        self.b += self.damping * (self.error_velocity - self.jacobian @ state.v) * self.dim_weight


BROKEN: list[tuple[type[Task], dict, str]] = [
    (OrientationWithoutJlog, {"frame": "l_wrist"}, r"Jacobian column \d+ \(\w+\): row \d is .*away from"),
    (TransformWithoutJlog, {"frame": "l_wrist"}, r"Jacobian column \d+ \(\w+\): row \d is .*away from"),
    (WrongDrift, {}, r"J̇q̇: row \d is "),
    (WrongSign, {"frame": "l_wrist"}, r"Jacobian column 0 \(KneePitch\): row \d is .*sample 0 of seed 0"),
    (IgnoresJoints, {"frame": "l_wrist", "joints": ARM["pepper"]}, r"not zero, but the joint is not in"),
    (MaskedDamping, {"joints": ARM["pepper"]}, r"b ≠ √w W \(a\* − J̇q̇\): row \d+ is"),
]


@pytest.mark.parametrize(("cls", "params", "message"), BROKEN, ids=[b[0].__name__ for b in BROKEN])
def test_the_kit_fails_broken_tasks(cls: type[Task], params: dict, message: str) -> None:
    """Each check can fail, and says which check, where (sample, seed, ‖e‖), which column/row, how much."""
    with pytest.raises(AssertionError, match=message) as err:
        check_task(cls, params, robot("pepper"))
    assert "relative error" in str(err.value) or "not zero" in str(err.value), str(err.value)
