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


def test_every_shipped_controller_yaml_validates_against_the_schema() -> None:
    """What an editor would check with `taskqp schema`: the shipped files pass, a broken one fails."""
    import jsonschema
    import yaml

    from taskqp.config import controller_schema
    from tests.conftest import ETC, ROOT

    validator = jsonschema.Draft202012Validator(controller_schema())
    files = [*ETC.glob("*.yaml"), *ROOT.glob("docs/examples/*/etc/*.yaml")]
    assert len(files) >= 5
    for path in files:
        errors = [e.message for e in validator.iter_errors(yaml.safe_load(path.read_text()))]
        assert not errors, (path, errors)
    broken = yaml.safe_load((ETC / "demo.yaml").read_text())
    broken["tasks"][0]["stiffness"] = -1.0
    broken["timestep"] = 0
    assert len(list(validator.iter_errors(broken))) == 2
