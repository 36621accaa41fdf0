"""The MuJoCo robot that behaves like Pepper's hardware: model from the URDF, actuation, touches, truth.

``SimRobot`` advances one control cycle per ``step`` (or ``command`` then ``advance``, which lets
the robot process overlap physics with the controller); the Zenoh process around it is
``taskqp.sim.process``. ``taskqp.sim.video.Recorder`` needs the optional ``video`` extra.

The names below are imported on first use, so that importing ``taskqp.sim.cli`` (every ``taskqp``
command does) does not import MuJoCo, which reads ``MUJOCO_GL`` once, at import.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_HOMES = {
    "SimConfig": "taskqp.sim.config",
    "SimModel": "taskqp.sim.model",
    "build_model": "taskqp.sim.model",
    "SimRobot": "taskqp.sim.robot",
    "Truth": "taskqp.sim.robot",
    "Scenario": "taskqp.sim.scenario",
    "Touch": "taskqp.sim.scenario",
}
__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module 'taskqp.sim' has no attribute {name!r}")
    return getattr(import_module(_HOMES[name]), name)
