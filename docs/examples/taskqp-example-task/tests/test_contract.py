"""The example task passes taskqp's contract kit and works in a controller, exactly like a built-in."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.registry import registry
from taskqp.testing import check_task

from taskqp_example_task.relative_position import RelativePositionTask

HANDS_APART = Path(__file__).resolve().parents[1] / "etc" / "hands_apart.yaml"


def test_registered_by_entry_point() -> None:
    entry = registry("tasks").entry("relative_position")
    assert entry.provider == "taskqp-example-task"
    assert entry.load() is RelativePositionTask


@pytest.mark.parametrize(
    "params",
    [
        {"frame": "l_wrist", "relative_to": "r_wrist"},
        {"frame": "r_gripper", "relative_to": "l_gripper", "weight": 2.0, "offset": [0.0, -0.3, 0.0]},
        {"frame": "l_wrist", "relative_to": "Head", "stiffness": 9, "damping": 1, "dim_weight": [1, 2, 2]},
    ],
)
def test_contract(params: dict) -> None:
    check_task("relative_position", params, "pepper")


def test_bad_config_names_the_key() -> None:
    from taskqp.config import validate_entry
    from taskqp.robot.model import load_robot

    robot = load_robot("pepper")
    _, cfg = validate_entry(
        "tasks",
        {"type": "relative_position", "frame": "l_wrist", "relative_to": "nope"},
        file=None,
        loc=("tasks", 0),
    )
    with pytest.raises(ConfigError, match="unknown frame 'nope'") as err:
        RelativePositionTask(cfg, robot)
    assert err.value.loc == ("relative_to",)
    short = {"type": "relative_position", "frame": "a", "relative_to": "b", "offset": [1, 2]}
    with pytest.raises(ConfigError, match=r"tasks\[0\]\.offset"):
        validate_entry("tasks", short, file=None, loc=("tasks", 0))


def test_hands_apart_converges(tmp_path: Path) -> None:
    log = tmp_path / "hands.parquet"
    ctrl = Controller.from_yaml(HANDS_APART, log_path=str(log))
    task = ctrl.tasks["hands"]
    assert isinstance(task, RelativePositionTask)
    steps = ctrl.run(2.0)
    assert steps == round(2.0 / ctrl.dt)
    assert ctrl.solver_failures == 0
    # Check the final offset on a fresh state at the commanded posture, not through the task itself.
    from taskqp.robot.state import RobotState

    state = RobotState(ctrl.robot)
    state.update(ctrl.q_d, np.zeros(ctrl.robot.nv))
    left = state.frame_placement(ctrl.robot.frame_id("l_wrist")).translation
    right = state.frame_placement(ctrl.robot.frame_id("r_wrist")).translation
    assert np.linalg.norm(left - right - np.array([0.0, 0.5, 0.0])) < 1e-3
    table = pq.read_table(log, columns=["solver.ok", "error.hands"])
    assert table.num_rows == steps
    assert min(table.column("solver.ok").to_pylist()) == 1.0
    errors = table.column("error.hands").to_pylist()
    assert errors[0] > 0.1 and errors[-1] < 1e-3
