"""The listing commands and the schema."""

from __future__ import annotations

import json
import subprocess

from tests.conftest import taskqp_command


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*taskqp_command(), *args], capture_output=True, text=True, timeout=120)


def test_robots_lists_the_three_modules() -> None:
    out = run("robots")
    assert out.returncode == 0, out.stderr
    for name, joints in (("pepper", 15), ("panda", 7), ("talos", 32)):
        assert any(
            line.startswith(name) and f"{joints} joints" in line for line in out.stdout.splitlines()
        ), out.stdout


def test_plugins_lists_providers() -> None:
    out = run("plugins")
    assert out.returncode == 0, out.stderr
    assert "posture" in out.stdout and "joint_limits" in out.stdout and "[taskqp]" in out.stdout


def test_schema_is_json_schema_with_every_type() -> None:
    out = run("schema")
    assert out.returncode == 0, out.stderr
    schema = json.loads(out.stdout)
    text = json.dumps(schema)
    for name in (
        "posture",
        "position",
        "orientation",
        "transform",
        "com",
        "joint_limits",
        "self_collision",
        "random_posture",
        "kinematic",
    ):
        assert f'"const": "{name}"' in text, name
    assert schema["properties"]["timestep"]["exclusiveMinimum"] == 0
