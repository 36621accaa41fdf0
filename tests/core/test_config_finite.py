"""inf and NaN are refused at load, anywhere in the controller YAML, with the usual one-line error."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from taskqp.config import load_controller_config
from taskqp.errors import ConfigError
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
