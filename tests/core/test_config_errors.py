"""Every kind of bad input gives one line naming the file, the key path and the reason; exit code 2."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from tests.conftest import taskqp_command

GOOD = """\
robot: pepper
timestep: 0.012
tasks:
  - type: posture
    stiffness: 5
  - type: position
    name: hand
    frame: l_wrist
constraints:
  - type: joint_limits
"""

CASES = {
    "unknown task type": (
        GOOD.replace("type: position", "type: positon"),
        "tasks[1].type",
        "unknown task 'positon'",
    ),
    "unknown constraint type": (
        GOOD.replace("joint_limits", "joint_limit"),
        "constraints[0].type",
        "unknown constraint 'joint_limit'",
    ),
    "unknown joint": (
        GOOD.replace("stiffness: 5", "stiffness: 5\n    target: {LElbowPitch: 0.2}"),
        "tasks[0].target.LElbowPitch",
        "unknown joint 'LElbowPitch'",
    ),
    "unknown frame": (
        GOOD.replace("frame: l_wrist", "frame: l_hand"),
        "tasks[1].frame",
        "unknown frame 'l_hand'",
    ),
    "wrong value type": (
        GOOD.replace("stiffness: 5", "stiffness: stiff"),
        "tasks[0].stiffness",
        "valid number",
    ),
    "negative stiffness": (
        GOOD.replace("stiffness: 5", "stiffness: -5"),
        "tasks[0].stiffness",
        "greater than or equal to 0",
    ),
    "negative weight": (
        GOOD.replace("stiffness: 5", "weight: -1"),
        "tasks[0].weight",
        "greater than or equal to 0",
    ),
    "duplicate task name": (
        GOOD.replace("name: hand", "name: posture"),
        "tasks[1].name",
        "duplicate name 'posture'",
    ),
    "unknown key": (GOOD.replace("stiffness: 5", "stifness: 5"), "tasks[0].stifness", "unknown key"),
    "unknown robot": (GOOD.replace("robot: pepper", "robot: peper"), "robot", "unknown robot 'peper'"),
    "negative timestep": (GOOD.replace("timestep: 0.012", "timestep: -1"), "timestep", "greater than 0"),
    "unknown solver": (GOOD + "solver: {backend: cplexx}\n", "solver.backend", "unknown QP backend 'cplexx'"),
    "bad dim_weight length": (
        GOOD.replace("frame: l_wrist", "frame: l_wrist\n    dim_weight: [1, 1]"),
        "tasks[1].dim_weight",
        "needs 3 values, got 2",
    ),
}


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*taskqp_command(), *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_config(case: str, tmp_path: Path) -> None:
    text, key, reason = CASES[case]
    path = tmp_path / "ctrl.yaml"
    path.write_text(text)
    result = run_cli("run", str(path), "--duration", "0.1")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr  # one line, no traceback
    assert str(path) in lines[0] and key in lines[0] and reason in lines[0], lines[0]


def test_missing_file(tmp_path: Path) -> None:
    result = run_cli("run", str(tmp_path / "nope.yaml"))
    assert result.returncode == 2
    assert result.stderr.strip() == f"taskqp: error: {tmp_path / 'nope.yaml'}: file not found"


def test_invalid_yaml(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("robot: pepper\ntasks: [\n")
    result = run_cli("run", str(path))
    assert result.returncode == 2 and "invalid YAML" in result.stderr and str(path) in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_missing_urdf(tmp_path: Path) -> None:
    module = tmp_path / "bot.yaml"
    module.write_text("name: bot\nurdf: missing.urdf\n")
    ctrl = tmp_path / "ctrl.yaml"
    ctrl.write_text("robot: bot.yaml\n")
    result = run_cli("run", str(ctrl))
    assert result.returncode == 2
    line = result.stderr.strip()
    assert str(module) in line and "urdf" in line and "file not found" in line and "missing.urdf" in line, (
        line
    )


def test_log_of_a_good_run_is_written(tmp_path: Path) -> None:
    path = tmp_path / "ctrl.yaml"
    path.write_text(GOOD)
    log = tmp_path / "out" / "log.parquet"
    result = run_cli("run", str(path), "--duration", "0.24", "--log", str(log))
    assert result.returncode == 0, result.stderr
    import pyarrow.parquet as pq

    table = pq.read_table(log)
    assert table.num_rows == 20
    assert "q_d.LShoulderPitch" in table.column_names and "error.hand" in table.column_names


def test_odd_keys_are_quoted_and_the_message_stays_one_line() -> None:
    from taskqp.errors import format_location

    assert format_location(("tasks", 1, "stiffness")) == "tasks[1].stiffness"
    assert format_location(("tasks", 0, "target", "a b\nc")) == "tasks[0].target['a b\\nc']"
    assert format_location(("limits", "")) == "limits['']"
