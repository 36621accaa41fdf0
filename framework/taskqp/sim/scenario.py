"""Scripted human touches (``etc/scenarios/*.yaml``): forces at points of links, on a timeline.

A touch pushes with ``force`` (N, world frame) at ``point`` (m, in the link frame, so it moves with
the link), starting at ``onset`` s after reset, for ``duration`` s, ramped linearly in over the first
``ramp`` s and out over the last ``ramp`` s. With ``stiffness`` (N/m) the touch is a hand rather than
a pure force: it presses in along the force's direction by |force| / stiffness (ramped the same way)
from where the point was at onset, and pushes with stiffness × how far it is pressed in, never pulling;
a link that yields feels less, one that gets away feels nothing.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from taskqp.errors import ConfigError
from taskqp.sim.config import Obstacle
from taskqp.yamlio import read_yaml, validate

if TYPE_CHECKING:  # scenarios are read where no MuJoCo is needed (taskqp demo's controller side)
    import mujoco

Vec3 = tuple[float, float, float]


class Touch(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    link: str
    point: Vec3  # m, link frame
    force: Vec3  # N, world frame
    onset: float = Field(ge=0)  # s, after reset
    duration: float = Field(gt=0)  # s
    ramp: float = Field(default=0.02, ge=0)  # s, in and out
    stiffness: float | None = Field(default=None, gt=0)  # N/m: a hand pressing in; None: a pure force

    @model_validator(mode="after")
    def _ramps_fit(self) -> Touch:
        if 2 * self.ramp > self.duration:
            raise ValueError("ramp in plus ramp out exceed the duration")
        return self

    @property
    def end(self) -> float:
        return self.onset + self.duration

    def scale(self, t: float) -> float:
        """Fraction of the full force applied at time ``t`` (s)."""
        if t < self.onset or t >= self.end:
            return 0.0
        if self.ramp == 0:
            return 1.0
        return min(1.0, (t - self.onset) / self.ramp, (self.end - t) / self.ramp)

    def point_in_world(self, data: mujoco.MjData, body: int) -> np.ndarray:
        """m, where the touched point is now."""
        return data.xpos[body] + data.xmat[body].reshape(3, 3) @ np.asarray(self.point)

    def wrench(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        body: int,
        t: float,
        anchor: np.ndarray | None = None,
    ) -> np.ndarray:
        """(force, torque about the body's COM) in world, as ``xfrc_applied`` takes them, at time ``t``;
        ``anchor``: with ``stiffness``, where the point was at onset (m, world)."""
        scale = self.scale(t)
        if scale == 0.0:  # before the onset, and after the end: a pressing hand has let go too
            return np.zeros(6)
        point = self.point_in_world(data, body)
        force = scale * np.asarray(self.force)
        if self.stiffness is not None and anchor is not None:
            magnitude = float(np.linalg.norm(self.force))
            direction = np.asarray(self.force) / magnitude if magnitude > 0 else np.zeros(3)
            pressed = scale * magnitude / self.stiffness - float((point - anchor) @ direction)
            force = self.stiffness * max(pressed, 0.0) * direction
        return np.concatenate([force, np.cross(point - data.xipos[body], force)])


class Scenario(BaseModel):
    """A timeline of touches, and the static things around the robot (e.g. a person's back); times are
    relative to :meth:`SimRobot.reset`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    description: str = ""
    touches: list[Touch] = []
    obstacles: list[Obstacle] = []  # added to the simulator config's own
    source: Path | None = Field(default=None, exclude=True)  # set by load(), for error messages

    def check_links(self, links: list[str]) -> None:
        """Every touch must name a link of the robot."""
        for i, touch in enumerate(self.touches):
            if touch.link not in links:
                raise ConfigError(
                    f"unknown link {touch.link!r}",
                    file=str(self.source) if self.source else None,
                    loc=("touches", i, "link"),
                )

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        """Read and validate a scenario file (errors as :class:`~taskqp.errors.ConfigError`)."""
        scenario = validate(cls, read_yaml(path), file=str(path))
        return scenario.model_copy(update={"source": Path(path).resolve()})
