"""Shared fixtures: robot models are loaded once per session (their geometry takes time)."""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

import pytest

from taskqp.robot.model import RobotModel, load_robot
from taskqp.sim.cli import etc_dir

ROOT = Path(__file__).resolve().parents[1]
ETC = etc_dir()  # framework/taskqp/etc, package data (the root's etc/ links to it)
ROBOTS = ("pepper", "panda", "talos")
os.environ.setdefault("MUJOCO_GL", "egl")


@functools.cache
def robot(name: str) -> RobotModel:
    return load_robot(name)


@pytest.fixture(params=ROBOTS)
def any_robot(request: pytest.FixtureRequest) -> RobotModel:
    return robot(request.param)


def taskqp_command() -> list[str]:
    """The console script of the running interpreter's environment."""
    return [sys.executable, "-m", "taskqp.cli"]
