"""Every built-in task passes the contract kit (finite-difference J and J̇q̇) on pepper, panda, talos."""

from __future__ import annotations

import pytest

from taskqp.testing import check_task
from tests.conftest import robot

HAND = {"pepper": "l_wrist", "panda": "panda_hand", "talos": "gripper_left_base_link"}
CASES = [
    ("posture", {}),
    ("posture", {"target": {}, "joints": None, "stiffness": 4.0, "damping": 1.0}),
    ("position", {"frame": "HAND"}),
    ("orientation", {"frame": "HAND"}),
    ("transform", {"frame": "HAND", "dim_weight": [1, 1, 1, 0.5, 0.5, 0.5], "weight": 3.0}),
    ("com", {}),
]


@pytest.mark.parametrize("robot_name", ["pepper", "panda", "talos"])
@pytest.mark.parametrize(("type_name", "params"), CASES)
def test_task_contract(robot_name: str, type_name: str, params: dict) -> None:
    params = {k: (HAND[robot_name] if v == "HAND" else v) for k, v in params.items()}
    check_task(type_name, params, robot(robot_name), samples=4)


def test_the_kit_catches_a_wrong_jacobian() -> None:
    """A task whose Jacobian has a sign error must fail the kit: the check can fail."""
    from taskqp.tasks.position import PositionTask

    class Broken(PositionTask):
        def compute(self, state) -> None:  # type: ignore[no-untyped-def]
            super().compute(state)
            self.jacobian[:, 0] *= -1.0

    with pytest.raises(AssertionError, match="Jacobian"):
        check_task(Broken, {"type": "position", "frame": "l_wrist"}, robot("pepper"))


def test_the_kit_catches_a_wrong_drift() -> None:
    from taskqp.tasks.com import CoMTask

    class Broken(CoMTask):
        def compute(self, state) -> None:  # type: ignore[no-untyped-def]
            super().compute(state)
            self.jdot_qdot[:] = 0.0

    with pytest.raises(AssertionError, match="J̇q̇"):
        check_task(Broken, {"type": "com"}, robot("pepper"))
