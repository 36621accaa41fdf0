"""``random_posture``: random set-points for chosen joints, as in the paper's second experiment."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from taskqp.controller import Controller
from taskqp.plugin import Plugin, PluginConfig
from taskqp_plugins.motion.sequence import posture_task


class RandomPostureConfig(PluginConfig):
    task: str = "posture"
    joints: list[str] | None = None  # None: every controlled joint
    hold: tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]] = (1.0, 3.0)  # s, min/max
    margin: Annotated[float, Field(ge=0, lt=0.5)] = 0.05  # × joint range kept away from each limit
    seed: int = 0


class RandomPosture(Plugin):
    """Every ``hold`` seconds (uniform in the range) draws a new uniform target within the limits."""

    Config = RandomPostureConfig

    def __init__(self, config: RandomPostureConfig, controller: Controller) -> None:
        super().__init__(config, controller)
        self.cfg = config
        self.task = posture_task(controller, config.task)
        robot = controller.robot
        names = config.joints if config.joints is not None else robot.joint_names
        self.indices = np.array(
            [robot.joint_index(j, loc=("joints", i)) for i, j in enumerate(names)], dtype=int
        )
        span = robot.limits.upper - robot.limits.lower
        self._low = (robot.limits.lower + config.margin * span)[self.indices]
        self._high = (robot.limits.upper - config.margin * span)[self.indices]
        self.rng = np.random.default_rng(config.seed)
        self._next_change = 0.0
        self.changes = 0

    def reset(self, ctrl: Controller) -> None:
        self.rng = np.random.default_rng(self.cfg.seed)
        self._next_change = ctrl.time
        self.changes = 0

    def before(self, ctrl: Controller) -> None:
        if ctrl.time + 1e-9 < self._next_change:
            return
        self.task.target[self.indices] = self.rng.uniform(self._low, self._high)
        self._next_change = ctrl.time + self.rng.uniform(*self.cfg.hold)
        self.changes += 1

    def log_values(self) -> dict[str, float]:
        return {"changes": float(self.changes)}
