"""The contract kit fails constraints and plugins broken on purpose, and says where and by how much.

(Tasks broken on purpose are in tests/tasks/test_tasks_contract.py; the built-ins pass the kit in
tests/constraints, tests/core/test_plugins.py and the example package's own tests.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from taskqp.constraints.base import INFINITY, Constraint, ConstraintRows
from taskqp.controller import Controller
from taskqp.plugin import Plugin
from taskqp.robot.state import RobotState
from taskqp.tasks.posture import PostureTask
from taskqp.testing import check_constraint, check_plugin
from tests.conftest import robot

CONTROLLER = {"robot": "pepper", "tasks": [{"type": "posture", "stiffness": 10.0}]}


class Unreachable(Constraint):
    """|q̈| ≤ 1 rad/s² and a row q̈₀ ≥ 5 that the box can never give. The QP relaxes the row to the
    box's reach, so checking the relaxed problem (as the kit once did) passed it."""

    max_rows = 1

    def update(self, state: RobotState) -> ConstraintRows:
        nv = self.robot.nv
        row = np.zeros((1, nv))
        row[0, 0] = 1.0
        return ConstraintRows(-np.ones(nv), np.ones(nv), row, np.array([5.0]), np.array([INFINITY]))


class CrossedBounds(Constraint):
    """A lower bound above the upper one on one joint."""

    def update(self, state: RobotState) -> ConstraintRows:
        lower, upper = -np.ones(self.robot.nv), np.ones(self.robot.nv)
        lower[3] = 2.0
        return ConstraintRows(lower, upper)


def test_the_kit_fails_a_constraint_whose_own_rows_cannot_hold() -> None:
    with pytest.raises(AssertionError) as err:
        check_constraint(Unreachable, {}, robot("pepper"))
    assert str(err.value) == (
        "Unreachable: own rows satisfiable: the solution violates the row_lower of row 0 (5, q̈ gives 1)"
        " by 0.8 (relative); the QP relaxed 1 of its rows to the bounds' reach; sample 0 of seed 0"
    )


def test_the_kit_fails_empty_bounds_naming_the_joint() -> None:
    with pytest.raises(
        AssertionError, match=r"empty bounds: joint 3 \(HeadYaw\): lower 2 > upper 1; sample 0"
    ):
        check_constraint(CrossedBounds, {}, robot("pepper"))


class AccumulatingReset(Plugin):
    """Moves the posture target 0.01 rad further on every reset(): restarting twice is not harmless."""

    def __init__(self, config: Any, controller: Controller) -> None:
        super().__init__(config, controller)
        self.offset = 0.0

    def reset(self, ctrl: Controller) -> None:
        self.offset += 0.01  # rad
        task = ctrl.tasks["posture"]
        assert isinstance(task, PostureTask)
        task.set_target(
            {"LShoulderPitch": float(ctrl.q_d[ctrl.robot.joint_index("LShoulderPitch")]) + self.offset}
        )


class CountsResets(Plugin):
    """Accumulates only in what it logs."""

    def __init__(self, config: Any, controller: Controller) -> None:
        super().__init__(config, controller)
        self.resets = 0

    def reset(self, ctrl: Controller) -> None:
        self.resets += 1

    def log_values(self) -> dict[str, float]:
        return {"resets": float(self.resets)}


class Unseeded(Plugin):
    """A fresh random target each run: two controllers built alike move differently."""

    def reset(self, ctrl: Controller) -> None:
        task = ctrl.tasks["posture"]
        assert isinstance(task, PostureTask)
        task.set_target({"LElbowRoll": float(np.random.default_rng().uniform(-1.0, -0.2))})


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (
            AccumulatingReset,
            r"AccumulatingReset: reset\(\) restarts \(a run after 4 resets against one after 1\): "
            r"q_d of LShoulderPitch differs by [\d.e-]+ rad \(tolerance 1e-12\); step \d+",
        ),
        (CountsResets, r"reset\(\) restarts .*: log_values\(\)\['resets'\] is 1.0 against 4.0; step 0"),
        (Unseeded, r"Unseeded: deterministic: q_d of LElbowRoll differs by [\d.e-]+ rad"),
    ],
)
def test_the_kit_fails_broken_plugins(cls: type[Plugin], message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_plugin(cls, {}, CONTROLLER)


def test_a_plugin_that_restarts_passes() -> None:
    """The same plugin as AccumulatingReset, but reset() restarts from the config: the kit passes it."""

    class Restarts(AccumulatingReset):
        def reset(self, ctrl: Controller) -> None:
            self.offset = 0.0
            super().reset(ctrl)

    check_plugin(Restarts, {}, CONTROLLER)
