"""``posture_sequence``: scripted posture targets at given times, as steps or as linear ramps."""

from __future__ import annotations

from typing import Annotated

import numpy as np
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
    # false: each waypoint's target is set when its time comes (a step); true: the target of each joint
    # a waypoint names moves linearly from where it was at the previous waypoint (or the start), and
    # reaches the waypoint's value at its time (a ramp at a set speed)
    interpolate: bool = False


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
        robot = controller.robot
        indices = [  # of each waypoint's joints in the joint vector; an unknown name is a ConfigError
            np.array([robot.joint_index(j, loc=("waypoints", i, "target", j)) for j in wp.target], dtype=int)
            for i, wp in enumerate(config.waypoints)
        ]
        order = sorted(range(len(config.waypoints)), key=lambda i: config.waypoints[i].at)
        self._waypoints = [config.waypoints[i] for i in order]
        self._indices = [indices[i] for i in order]
        self._values = [np.array(list(w.target.values()), dtype=float) for w in self._waypoints]
        self._next = 0
        self._t0 = 0.0
        self._ramp_from = self.task.target.copy()  # rad: the target when the last waypoint was reached
        self._ramp_t = 0.0  # s after start: when it was reached

    def reset(self, ctrl: Controller) -> None:
        self._restart(ctrl)

    def _restart(self, ctrl: Controller) -> None:
        self._next = 0
        self._t0 = ctrl.time
        self._ramp_from = self.task.target.copy()
        self._ramp_t = 0.0

    def before(self, ctrl: Controller) -> None:
        t = ctrl.time - self._t0
        if self.cfg.loop and self._next == len(self._waypoints):
            period = self.cfg.period or self._waypoints[-1].at
            if t + 1e-9 >= period:  # the same rounding allowance as the waypoint times
                self._restart(ctrl)  # before the waypoints: the first of the period is set at its time
                t = 0.0
        while self._next < len(self._waypoints) and self._waypoints[self._next].at <= t + 1e-9:
            self.task.set_target(self._waypoints[self._next].target)
            self._ramp_from[:] = self.task.target
            self._ramp_t = self._waypoints[self._next].at
            self._next += 1
        if self.cfg.interpolate and self._next < len(self._waypoints):
            # the next waypoint is still ahead: at > t ≥ the last one's time
            idx, value = self._indices[self._next], self._values[self._next]
            s = (t - self._ramp_t) / (self._waypoints[self._next].at - self._ramp_t)
            start = self._ramp_from[idx]
            self.task.target[idx] = start + s * (value - start)

    def log_values(self) -> dict[str, float]:
        return {"waypoint": float(self._next)}
