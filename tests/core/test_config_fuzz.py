"""Fuzzing the controller YAML: any mutation of a good file either loads or gives a ConfigError.

Hypothesis replaces, deletes and adds keys anywhere in a known-good configuration; building the
controller must never fail with anything but a one-line taskqp error (no other exception type).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from taskqp.config import load_controller_config
from taskqp.controller import Controller
from taskqp.errors import TaskqpError
from tests.conftest import robot

GOOD: dict[str, Any] = {
    "robot": "pepper",
    "timestep": 0.012,
    "duration": 0.1,
    "solver": {"backend": "proxsuite", "regularization": 1e-6},
    "tasks": [
        {"type": "posture", "stiffness": 5.0, "target": {"LShoulderPitch": 0.2}},
        {"type": "position", "name": "hand", "frame": "l_wrist", "position": [0.2, 0.2, 0.8], "weight": 10.0},
        {"type": "orientation", "frame": "r_wrist", "rpy": [0.0, 0.1, 0.0], "dim_weight": [1, 1, 1]},
    ],
    "constraints": [{"type": "joint_limits", "interaction_distance": 0.1}, {"type": "self_collision"}],
    "plugins": [{"type": "random_posture", "hold": [0.1, 0.2], "joints": ["LShoulderRoll"]}],
}

values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(-2, 2), max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
    st.sampled_from(["posture", "position", "l_wrist", "LShoulderPitch", "joint_limits", "daqp", "zenoh"]),
)


def paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(node, dict):
        for key, child in node.items():
            out += paths(child, (*prefix, key))
    elif isinstance(node, list):
        for i, child in enumerate(node):
            out += paths(child, (*prefix, i))
    return out


@st.composite
def mutated(draw: st.DrawFn) -> dict[str, Any]:
    config = copy.deepcopy(GOOD)
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from(paths(config)[1:]))
        parent = config
        for part in where[:-1]:
            parent = parent[part]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "replace":
            parent[where[-1]] = draw(values)
        elif action == "delete":
            del parent[where[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=6))] = draw(values)
        if not isinstance(config, dict) or not all(isinstance(config.get(k, []), list) for k in ("tasks",)):
            break
    return config


# derandomize: CI replays the same 200 cases; run with --hypothesis-seed=random locally to explore more.
@settings(max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_configs_load_or_fail_cleanly(tmp_path_factory: Any, config: dict[str, Any]) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "ctrl.yaml"
    path.write_text(yaml.safe_dump(config))
    try:
        parsed, file = load_controller_config(path)
        controller = Controller(
            parsed, file=file, robot=robot("pepper") if parsed.robot == "pepper" else None
        )
        controller.run(0.036)
    except TaskqpError as exc:
        message = str(exc)
        assert "\n" not in message and message, message
        assert str(path) in message or "unknown robot" in message, message
        return
    # Accepted: the run must have produced finite commands.
    assert all(math.isfinite(x) for x in controller.q_d)


def numeric_leaves(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    return [where for where in paths(node, prefix) if where and isinstance(_at(node, where), float | int)]


def _at(node: Any, where: tuple[Any, ...]) -> Any:
    for part in where:
        node = node[part]
    return node


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    st.sampled_from(numeric_leaves(GOOD)),
    st.sampled_from([math.inf, -math.inf, math.nan, "inf", "-inf", "nan", "Infinity"]),
)
def test_non_finite_numbers_are_refused_at_load(
    tmp_path_factory: Any, where: tuple[Any, ...], value: Any
) -> None:
    """Any number of the good file set to inf or NaN (YAML's own, or a string pydantic parses as a
    float) is refused at load, naming the file and that key."""
    from taskqp.errors import ConfigError, format_location

    config = copy.deepcopy(GOOD)
    _at(config, where[:-1])[where[-1]] = value
    path = tmp_path_factory.mktemp("fuzz") / "ctrl.yaml"
    path.write_text(yaml.safe_dump(config))
    try:
        load_controller_config(path)
    except ConfigError as exc:
        assert str(exc).startswith(f"{path}: {format_location(where)}: "), str(exc)
        assert "\n" not in str(exc)
        return
    raise AssertionError(f"{format_location(where)} = {value!r} was accepted")
