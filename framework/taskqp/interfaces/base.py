"""The robot interface contract (ros2_control's hardware interface, reduced to what we need).

Lifecycle: ``configure`` (constructor) -> ``start`` (returns the first sensors) -> ``read`` /
``write`` once per control cycle -> ``stop``. Joint vectors are ordered as ``joint_names``, the
controlled joints of the robot module. The in-process kinematic robot and the Zenoh client are
interchangeable behind this contract.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict


@dataclass
class Sensors:
    """What the robot reports each cycle; ``q`` are joint encoders (rad), the only feedback."""

    q: np.ndarray
    seq: int  # the robot's cycle counter
    stamp: float  # s, robot clock
    extra: dict[str, Any] = field(default_factory=dict)  # e.g. safety counters from the robot process


@dataclass
class Command:
    """What the controller sends each cycle: desired positions (rad), velocities and torques."""

    q: np.ndarray
    qdot: np.ndarray
    tau: np.ndarray
    seq: int  # the sensors' seq this command answers


class InterfaceConfig(BaseModel):
    """Base of interface YAML sections; subclasses add their own keys."""

    model_config = ConfigDict(extra="forbid")
    type: str


class RobotInterface(ABC):
    """Read sensors, write commands, for the named joints."""

    Config: ClassVar[type[InterfaceConfig]] = InterfaceConfig
    drives_clock: ClassVar[bool] = False  # True when read() blocks until the robot's next cycle
    latency_cycles: int | None = None  # cycles from a state to the cycle using its answer, if known

    def __init__(self, config: InterfaceConfig, joint_names: list[str], timestep: float, robot: Any) -> None:
        self.config = config
        self.joint_names = list(joint_names)
        self.timestep = timestep
        # Set by Controller.run: a read() that waits (for a robot coming back) gives up when it says so.
        self.stop_requested: Callable[[], bool] = lambda: False

    @abstractmethod
    def start(self, initial_q: np.ndarray) -> Sensors:
        """Connect and return the first sensors; ``initial_q`` is the module's default posture."""

    @abstractmethod
    def read(self) -> Sensors:
        """The latest sensors (blocking until the next cycle where :attr:`drives_clock`)."""

    @abstractmethod
    def write(self, command: Command) -> None:
        """Send one command."""

    def stop(self) -> None:  # noqa: B027 - optional hook, most interfaces have nothing to release
        """Disconnect; must be safe to call twice."""

    def log_values(self) -> dict[str, float]:
        """Scalars logged as ``interface.<key>`` each iteration; the same keys every call after start()."""
        return {}
