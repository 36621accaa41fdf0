"""inf and NaN are refused at load, anywhere in the controller YAML, with the usual one-line error."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from taskqp.config import ControllerConfig, load_controller_config
from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.robot.module import load_robot_module
from taskqp.sim.config import SimConfig
from taskqp.sim.scenario import Scenario
from tests.conftest import taskqp_command

GOOD = """\
robot: pepper
timestep: 0.012
solver: {regularization: 1.0e-6}
tasks:
  - {type: posture, stiffness: 5, weight: 1, target: {LShoulderPitch: 0.2}}
  - {type: position, name: hand, frame: l_wrist, position: [0.2, 0.2, 0.8]}
constraints:
  - {type: joint_limits, damping_offset: 0.5}
plugins:
  - {type: random_posture, hold: [0.1, 0.2]}
"""

# (replace, with, key path); YAML's own .inf/.nan and the strings pydantic parses as floats.
CASES = [
    ("stiffness: 5", "stiffness: inf", "tasks[0].stiffness"),
    ("stiffness: 5", "stiffness: .inf", "tasks[0].stiffness"),
    ("weight: 1", "weight: inf", "tasks[0].weight"),
    ("timestep: 0.012", "timestep: inf", "timestep"),
    ("LShoulderPitch: 0.2", "LShoulderPitch: .nan", "tasks[0].target.LShoulderPitch"),
    ("0.2, 0.8]", "nan, 0.8]", "tasks[1].position[1]"),
    ("regularization: 1.0e-6", "regularization: inf", "solver.regularization"),
    ("damping_offset: 0.5", "damping_offset: .inf", "constraints[0].damping_offset"),
    ("hold: [0.1, 0.2]", "hold: [0.1, .inf]", "plugins[0].hold[1]"),
]


@pytest.mark.parametrize(("old", "new", "key"), CASES)
def test_non_finite_values_are_refused_at_load(tmp_path: Path, old: str, new: str, key: str) -> None:
    assert old in GOOD
    path = tmp_path / "ctrl.yaml"
    path.write_text(GOOD.replace(old, new))
    with pytest.raises(ConfigError) as err:
        load_controller_config(path)
    message = str(err.value)
    assert message.startswith(f"{path}: {key}: "), message
    assert "finite" in message or "greater than" in message, message  # NaN fails a ≥ bound first
    assert "\n" not in message


def test_the_good_file_loads(tmp_path: Path) -> None:
    path = tmp_path / "ctrl.yaml"
    path.write_text(GOOD)
    load_controller_config(path)


def test_cli_exits_2_with_one_line(tmp_path: Path) -> None:
    path = tmp_path / "ctrl.yaml"
    path.write_text(GOOD.replace("stiffness: 5", "stiffness: inf"))
    result = subprocess.run(
        [*taskqp_command(), "run", str(path), "--duration", "0.1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [
        f"taskqp: error: {path}: tasks[0].stiffness: must be a finite number, got inf"
    ]


ROOT = Path(__file__).resolve().parents[2]

# (file, replace, with, key path): every other YAML the project loads, through the same check.
OTHER_FILES = [
    (
        "robots/taskqp_robots/panda.yaml",
        "panda_joint4: -2.356",
        "panda_joint4: .nan",
        "default_posture.panda_joint4",
    ),
    (
        "robots/taskqp_robots/panda.yaml",
        "panda_joint1: {acceleration: 15.0}",
        "panda_joint1: {acceleration: .inf}",
        "limits.panda_joint1.acceleration",
    ),
    ("etc/scenarios/push_left_forearm.yaml", "[0.0, 10.0, 0.0]", "[0.0, .inf, 0.0]", "touches[0].force[1]"),
    ("etc/scenarios/push_left_forearm.yaml", "onset: 1.0", "onset: inf", "touches[0].onset"),
    ("etc/sim/pepper.yaml", "kp: 20.0", "kp: .inf", "actuators.default.kp"),
    ("etc/sim/pepper.yaml", "settle_time: 0.5", "settle_time: .inf", "settle_time"),
]


def _load(kind: str, path: Path) -> object:
    if kind.startswith("robots/"):
        return load_robot_module(path)
    if kind.startswith("etc/scenarios/"):
        return Scenario.load(path)
    return SimConfig.load(path)


@pytest.mark.parametrize(("source", "old", "new", "key"), OTHER_FILES)
def test_non_finite_values_are_refused_in_every_yaml(
    tmp_path: Path, source: str, old: str, new: str, key: str
) -> None:
    text = (ROOT / source).read_text()
    assert old in text
    path = tmp_path / Path(source).name
    path.write_text(text.replace(old, new))
    with pytest.raises(ConfigError) as err:
        _load(source, path)
    message = str(err.value)
    assert message.startswith(f"{path}: {key}: must be a finite number, got "), message
    assert "\n" not in message


def test_the_unchanged_files_load(tmp_path: Path) -> None:
    for source, *_ in OTHER_FILES:
        path = tmp_path / Path(source).name
        path.write_text((ROOT / source).read_text())
        _load(source, path)


@pytest.mark.parametrize(
    ("override", "key"),
    [({"timestep": float("inf")}, "timestep"), ({"solver": {"eps_abs": float("inf")}}, "solver.eps_abs")],
)
def test_a_config_built_in_python_is_checked_by_the_controller(override: dict, key: str) -> None:
    config = ControllerConfig.model_validate({"robot": "pepper", **override})
    with pytest.raises(ConfigError) as err:
        Controller(config)
    assert str(err.value) == f"{key}: must be a finite number, got inf"
