"""``posture_sequence``: scripted posture targets at given times."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.plugin import Plugin, PluginConfig
from taskqp.tasks.posture import PostureTask


class Waypoint(BaseModel):
    model_config = ConfigDict(extra="forbid")

    at: Annotated[float, Field(ge=0)]  # s after start
    target: dict[str, float]  # rad, by joint name; partial


class PostureSequenceConfig(PluginConfig):
    task: str = "posture"  # the posture task to drive
    waypoints: list[Waypoint]
    loop: bool = False  # start over once ``period`` s have passed since the (re)start
    period: Annotated[float, Field(gt=0)] | None = None  # s, with loop


def posture_task(ctrl: Controller, name: str) -> PostureTask:
    """The posture task called ``name``, or a ConfigError naming the plugin key."""
    task = ctrl.tasks.get(name)
    if not isinstance(task, PostureTask):
        raise ConfigError(f"no posture task named {name!r} (tasks: {sorted(ctrl.tasks)})", loc=("task",))
    return task


class PostureSequence(Plugin):
    """Sets the posture task's target to each waypoint when its time comes."""

    Config = PostureSequenceConfig

    def __init__(self, config: PostureSequenceConfig, controller: Controller) -> None:
        super().__init__(config, controller)
        self.cfg = config
        self.task = posture_task(controller, config.task)
        for i, wp in enumerate(config.waypoints):
            for joint in wp.target:
                controller.robot.joint_index(joint, loc=("waypoints", i, "target", joint))
        self._waypoints = sorted(config.waypoints, key=lambda w: w.at)
        self._next = 0
        self._t0 = 0.0

    def reset(self, ctrl: Controller) -> None:
        self._next = 0
        self._t0 = ctrl.time

    def before(self, ctrl: Controller) -> None:
        t = ctrl.time - self._t0
        while self._next < len(self._waypoints) and self._waypoints[self._next].at <= t + 1e-9:
            self.task.set_target(self._waypoints[self._next].target)
            self._next += 1
        if self.cfg.loop and self._next == len(self._waypoints):
            period = self.cfg.period or self._waypoints[-1].at
            if t + 1e-9 >= period:  # the same rounding allowance as the waypoint times
                self._next = 0
                self._t0 = ctrl.time

    def log_values(self) -> dict[str, float]:
        return {"waypoint": float(self._next)}
