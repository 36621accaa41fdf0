"""`taskqp config` checks what `taskqp run` checks, keeps `robot:` as written, and every message
writes files one way: relative to the working directory inside it, absolute outside."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from taskqp.cli import main
from taskqp.robot.module import example_robot_data_dir
from tests.core.test_config_errors import CASES

Z1_URDF = example_robot_data_dir() / "z1_description" / "urdf" / "z1.urdf"


def outcome(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    return code, capsys.readouterr().err


@pytest.mark.parametrize("case", sorted(CASES))
def test_config_refuses_what_run_refuses(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, key, _ = CASES[case]
    path = tmp_path / "ctrl.yaml"
    path.write_text(text)
    run = outcome(capsys, "run", str(path), "--duration", "0.012", "--log", "")
    config = outcome(capsys, "config", str(path))
    assert run[0] == 2 and key in run[1]
    assert config == run


@pytest.mark.parametrize(
    ("module", "message"),
    [
        ("name: bot\nurdf: missing.urdf\n", "urdf: file not found: "),
        (f"name: bot\nurdf: {Z1_URDF}\nframes: [tool]\n", "frames[0]: unknown frame 'tool'"),
        (f"name: bot\nurdf: {Z1_URDF}\nlimitz: {{}}\n", "limitz: unknown key"),
        (
            f"name: bot\nurdf: {Z1_URDF}\njoints: [joint1, joint2, joint1]\n",
            "joints[2]: duplicate joint 'joint1'",
        ),
    ],
)
def test_a_broken_robot_module_fails_config_as_it_fails_run(
    module: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "bot.yaml").write_text(module)
    (tmp_path / "ctrl.yaml").write_text("robot: bot.yaml\n")
    run = outcome(capsys, "run", str(tmp_path / "ctrl.yaml"), "--duration", "0.012", "--log", "")
    assert run[0] == 2 and run[1].startswith(f"taskqp: error: {tmp_path / 'bot.yaml'}: {message}"), run
    assert outcome(capsys, "config", str(tmp_path / "ctrl.yaml")) == run
    assert len(run[1].splitlines()) == 1


def test_duplicate_joints_name_the_repeat(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "bot.yaml").write_text(f"name: bot\nurdf: {Z1_URDF}\njoints: [joint1, joint2, joint1]\n")
    assert outcome(capsys, "robots", str(tmp_path / "bot.yaml")) == (
        2,
        f"taskqp: error: {tmp_path / 'bot.yaml'}: joints[2]: duplicate joint 'joint1' (also joints[0])\n",
    )


def test_the_printed_config_loads_where_it_is_saved(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Run from above the controller's folder, `robot:` relative to the file: printed as written, so
    saving the output beside the original gives a file that runs."""
    (tmp_path / "cell" / "robots").mkdir(parents=True)
    (tmp_path / "cell" / "robots" / "z1.yaml").write_text(f"name: z1\nurdf: {Z1_URDF}\n")
    (tmp_path / "cell" / "ctrl.yaml").write_text(
        "robot: robots/z1.yaml\ntasks: [{type: posture, stiffness: 5}]\n"
    )
    monkeypatch.chdir(tmp_path)
    assert main(["config", "cell/ctrl.yaml"]) == 0
    printed = capsys.readouterr().out
    assert yaml.safe_load(printed)["robot"] == "robots/z1.yaml"
    Path("cell/full.yaml").write_text(printed)
    assert main(["run", "cell/full.yaml", "--duration", "0.12", "--log", ""]) == 0
    assert "ran 10 steps" in capsys.readouterr().out


def test_files_are_written_one_way_in_every_message(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The controller file as given and the module file it names, both inside the working directory:
    both relative, `..` resolved; the same run from elsewhere: both absolute."""
    (tmp_path / "cell" / "robots").mkdir(parents=True)
    (tmp_path / "cell" / "robots" / "bot.yaml").write_text("name: bot\nurdf: bot.urdf\n")
    (tmp_path / "cell" / "ctrl.yaml").write_text("robot: ../cell/robots/bot.yaml\ntasks: [{type: postur}]\n")
    monkeypatch.chdir(tmp_path)
    _, err = outcome(capsys, "run", "cell/./ctrl.yaml")
    assert err.startswith("taskqp: error: cell/ctrl.yaml: tasks[0].type: unknown task 'postur'"), err
    (tmp_path / "cell" / "ctrl.yaml").write_text("robot: ../cell/robots/bot.yaml\n")
    _, err = outcome(capsys, "run", "cell/ctrl.yaml")
    assert err == "taskqp: error: cell/robots/bot.yaml: urdf: file not found: cell/robots/bot.urdf\n"
    monkeypatch.chdir("/proc")  # outside: everything absolute
    _, err = outcome(capsys, "run", str(tmp_path / "cell" / "ctrl.yaml"))
    bot = tmp_path / "cell" / "robots"
    assert err == f"taskqp: error: {bot / 'bot.yaml'}: urdf: file not found: {bot / 'bot.urdf'}\n"
