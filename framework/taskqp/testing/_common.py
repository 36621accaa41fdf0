"""What the contract kit's checks share: robots, random states, building from params, failures."""

from __future__ import annotations

from typing import Any

import numpy as np

from taskqp.config import validate_entry
from taskqp.robot.model import RobotModel, load_robot


def robot_model(robot: str | RobotModel) -> RobotModel:
    return robot if isinstance(robot, RobotModel) else load_robot(robot)


def random_state(
    robot: RobotModel, rng: np.random.Generator, spread: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Uniform within the limits (spread 1), or within ± spread × range around the default posture,
    with velocities up to spread × the limit (at most 2 rad/s)."""
    if spread >= 1.0:
        q = robot.random_configuration(rng, margin=0.05)
    else:
        span = robot.limits.upper - robot.limits.lower
        q = np.clip(
            robot.default_q + rng.uniform(-spread, spread, robot.nv) * span,
            robot.limits.lower,
            robot.limits.upper,
        )
    v = rng.uniform(-1.0, 1.0, robot.nv) * np.minimum(robot.limits.velocity, 2.0) * min(spread, 1.0)
    return q, v


def build(kind: str, kind_or_class: str | type, params: dict[str, Any]) -> tuple[type, Any]:
    """(class, validated config) from a registered type name, or directly from a class."""
    if isinstance(kind_or_class, str):
        return validate_entry(kind, {"type": kind_or_class, **params}, file=None, loc=(kind,))
    cls: Any = kind_or_class
    return cls, cls.Config.model_validate({"type": cls.__name__, **params})


def fail(name: str, check: str, detail: str, where: str) -> AssertionError:
    """The one format of every kit failure: which object, which check, what and by how much, where."""
    return AssertionError(f"{name}: {check}: {detail}; {where}")
