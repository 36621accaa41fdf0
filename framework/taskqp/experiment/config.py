"""Experiment YAML (``etc/experiments/*.yaml``): a controller without plugins, the scene, the scripted
pushes, the *cases* (e.g. one per target posture; each adds the plugins that move the arm) and the
*conditions* compared (each adds its plugins, e.g. an observer and the compliance law, or nothing).
A run is one (seed, case, condition); its plugins are the case's then the condition's. A plugin entry's
``seed`` is offset by the run's seed, as are the robot's encoder noise and the push schedule.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from taskqp.config import ControllerConfig, validate_entry
from taskqp.errors import ConfigError
from taskqp.sim.scenario import Scenario, Touch
from taskqp.yamlio import read_yaml, validate

Positive = Annotated[float, Field(gt=0)]
Range = tuple[Annotated[float, Field(ge=0)], Annotated[float, Field(ge=0)]]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Site(_Strict):
    link: str
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, link frame


class PushSchedule(_Strict):
    """Pushes one after the other, each at a random site in a random direction (uniform on the sphere)."""

    sites: list[Site] = Field(min_length=1)
    start: Annotated[float, Field(ge=0)] = 2.0  # s, the first onset
    gap: Range = (1.5, 3.0)  # s of push-free motion between two pushes (min, max)
    duration: Range = (0.5, 1.0)  # s, ramps included
    force: Range = (5.0, 20.0)  # N
    ramp: Annotated[float, Field(ge=0)] = 0.05  # s
    end: Annotated[float, Field(ge=0)] = 1.0  # s before the run's end with no push starting
    stiffness: Positive | None = None  # N/m: hands pressing in (see taskqp.sim.scenario); None: forces

    @model_validator(mode="after")
    def _ordered(self) -> PushSchedule:
        for key in ("gap", "duration", "force"):
            low, high = getattr(self, key)
            if low > high:
                raise ValueError(f"{key}: minimum {low} above maximum {high}")
        if self.duration[0] < 2 * self.ramp:
            raise ValueError("duration: shorter than its two ramps")
        return self

    def touches(self, seed: int, duration: float) -> list[Touch]:
        rng = np.random.default_rng(seed)
        out: list[Touch] = []
        onset = self.start
        while onset + self.duration[1] <= duration - self.end:
            site = self.sites[int(rng.integers(len(self.sites)))]
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            length = float(rng.uniform(*self.duration))
            force = float(rng.uniform(*self.force)) * direction
            out.append(
                Touch(
                    link=site.link,
                    point=site.point,
                    force=(float(force[0]), float(force[1]), float(force[2])),
                    onset=round(onset, 3),
                    duration=round(length, 3),
                    ramp=self.ramp,
                    stiffness=self.stiffness,
                )
            )
            onset += length + float(rng.uniform(*self.gap))
        return out


class Variant(_Strict):
    name: str = Field(min_length=1)
    plugins: list[dict[str, Any]] = []


class MetricSettings(_Strict):
    warmup: Annotated[float, Field(ge=0)] = 0.5  # s left out at the start
    late: Annotated[float, Field(ge=0)] = 0.1  # s after a push in which a detection counts for it
    settle: Annotated[float, Field(ge=0)] = 0.5  # s after a push not counted as push-free motion
    torque_floor: Annotated[float, Field(ge=0)] = 0.1  # N·m


class ExperimentConfig(_Strict):
    description: str = ""
    duration: Positive  # s of robot time per run
    controller: dict[str, Any]  # a controller YAML mapping; cases and conditions add its plugins
    scenario: str | None = None  # obstacles and fixed touches, relative to this file
    pushes: PushSchedule | None = None
    monitored: list[str] = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"]
    observer: str = "contact_observer"  # name of the observer plugin: its log columns' prefix
    figure_joint: str = "LShoulderRoll"
    cases: list[Variant] = [Variant(name="run")]
    conditions: list[Variant] = Field(min_length=1)
    metrics: MetricSettings = MetricSettings()
    table: list[str] = []  # metric names in the printed table (default: all)
    source: Path | None = Field(default=None, exclude=True)

    @model_validator(mode="after")
    def _unique(self) -> ExperimentConfig:
        for key in ("cases", "conditions"):
            names = [v.name for v in getattr(self, key)]
            if len(set(names)) != len(names):
                raise ValueError(f"{key}: names must be distinct, got {names}")
        return self

    @property
    def file(self) -> str | None:
        return str(self.source) if self.source else None

    def scene(self) -> Scenario:
        if self.scenario is None:
            return Scenario()
        path = Path(self.scenario)
        if not path.is_absolute() and self.source is not None:
            path = self.source.parent / path
        return Scenario.load(path)

    def controller_config(self, case: int, condition: int, seed: int, endpoint: str) -> ControllerConfig:
        """The controller of one run, talking to the robot process at ``endpoint`` with truth on."""
        plugins = [
            {**p, "seed": p["seed"] + seed} if isinstance(p.get("seed"), int) else p
            for p in (*self.cases[case].plugins, *self.conditions[condition].plugins)
        ]
        # A robot process just started, or rendering video, may take a while to answer on a loaded
        # machine; a robot process that died ends the run at once anyway (the runner polls it).
        interface = {"connect_timeout": 60.0, "timeout": 20.0, **self.controller.get("interface", {})}
        interface |= {"endpoint": endpoint, "truth": True}
        data = {**self.controller, "plugins": plugins, "interface": interface, "duration": self.duration}
        return validate(ControllerConfig, data, file=self.file, prefix=("controller",))

    def check(self) -> None:
        """Every plugin entry validated against its class, before any robot process starts."""
        base = validate(ControllerConfig, self.controller, file=self.file, prefix=("controller",))
        for section in ("tasks", "constraints"):
            for i, entry in enumerate(getattr(base, section)):
                validate_entry(section, entry, file=self.file, loc=("controller", section, i))
        for key in ("cases", "conditions"):
            for i, variant in enumerate(getattr(self, key)):
                for j, entry in enumerate(variant.plugins):
                    validate_entry("plugins", entry, file=self.file, loc=(key, i, "plugins", j))
        self.scene()

    @classmethod
    def load(cls, path: str | Path) -> ExperimentConfig:
        data = read_yaml(path)
        if not isinstance(data, dict):
            raise ConfigError("expected a mapping at the top level", file=str(path))
        config = validate(cls, data, file=str(path))
        return config.model_copy(update={"source": Path(path).resolve()})
