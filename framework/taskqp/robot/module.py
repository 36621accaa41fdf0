"""Robot modules: the static, declarative description of a robot (mc_rtc's RobotModule).

A module is a YAML file validated by :class:`RobotModule`. Robots are found by name through the
``taskqp.robots`` entry point group -- an entry names a Python package that holds ``<name>.yaml`` --
or by the path of a module YAML.
"""

from __future__ import annotations

import importlib.resources
import os
import sys
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from taskqp.errors import ConfigError, RegistryError, display_path
from taskqp.registry import registry
from taskqp.yamlio import read_yaml, validate

ERD_PREFIX = "example-robot-data:"  # urdf: "example-robot-data:panda_description/urdf/panda.urdf"


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LimitOverride(Strict):
    """Replaces URDF limits of one joint; units rad, rad/s, rad/s², N·m."""

    lower: float | None = None
    upper: float | None = None
    velocity: Annotated[float, Field(gt=0)] | None = None
    acceleration: Annotated[float, Field(gt=0)] | None = None
    effort: Annotated[float, Field(gt=0)] | None = None


class CollisionPair(Strict):
    """Two links whose collision geometries must stay apart."""

    body1: str
    body2: str
    interaction_distance: Annotated[float, Field(gt=0)] | None = None  # m; None: constraint default
    safety_distance: Annotated[float, Field(ge=0)] | None = None  # m


class SelfCollision(Strict):
    """Either an explicit list of ``pairs`` or ``auto``: all non-adjacent link pairs minus exclusions."""

    mode: Literal["pairs", "auto"] = "pairs"
    pairs: list[CollisionPair] = []
    exclude: list[tuple[str, str]] = []  # with auto: link pairs to leave out
    srdf: str | None = None  # with auto: disabled pairs from an SRDF (same path rules as the URDF)


class RobotModule(Strict):
    """What a robot is, independent of any controller."""

    name: str
    urdf: str  # relative to the module file, absolute, or "example-robot-data:<path>"
    # Controlled joints (no repeats, checked by RobotModel); the others are locked at default_posture.
    joints: list[str] | Literal["all"] = "all"
    default_posture: dict[str, float] = {}  # rad; joints not named are at 0 (clamped into limits)
    default_acceleration_limit: Annotated[float, Field(gt=0)] = 50.0  # rad/s², URDFs carry none
    limits: dict[str, LimitOverride] = {}
    frames: list[str] = []  # frames of interest (shown by `taskqp robots`, checked to exist)
    self_collision: SelfCollision = SelfCollision()
    package_dirs: list[str] = []  # where package:// URIs are resolved, same path rules

    # Set by the loader, not by the YAML: the directory the module came from.
    source: Path | None = Field(default=None, exclude=True)

    def resolve_path(self, value: str, key: str) -> Path:
        """Resolve a path written in this module; a missing file names the module and the key."""
        if value.startswith(ERD_PREFIX):
            path = example_robot_data_dir() / value[len(ERD_PREFIX) :]
        else:
            path = Path(value)
            if not path.is_absolute() and self.source is not None:
                path = self.source.parent / path
        path = Path(os.path.normpath(path))  # pinocchio finds no mesh under a package dir with ".."
        if not path.exists():
            raise ConfigError(f"file not found: {display_path(path)}", file=self.source_name, loc=(key,))
        return path

    @property
    def source_name(self) -> str | None:
        return str(self.source) if self.source is not None else None

    @property
    def urdf_path(self) -> Path:
        return self.resolve_path(self.urdf, "urdf")

    @property
    def package_paths(self) -> list[Path]:
        paths = [self.resolve_path(p, "package_dirs") for p in self.package_dirs]
        if self.urdf.startswith(ERD_PREFIX):
            paths.append(example_robot_data_dir().parent.parent)  # package://example-robot-data/robots/...
            paths.append(example_robot_data_dir())  # package://<robot>_description/...
        return paths


def example_robot_data_dir() -> Path:
    """``share/example-robot-data/robots`` of the installed example-robot-data (a data-only wheel)."""
    candidates = [Path(p) / "cmeel.prefix" for p in sys.path if p]
    for prefix in candidates:
        robots = prefix / "share" / "example-robot-data" / "robots"
        if robots.is_dir():
            return robots
    raise ConfigError(
        "example-robot-data is not installed: pip install 'taskqp[robots]' (it provides panda and talos)"
    )


def load_robot_module(name_or_path: str | Path) -> RobotModule:
    """A module by registered name (``pepper``) or by the path of its YAML file."""
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or "/" in text:
        path = Path(text)
    else:
        try:
            package = registry("robots").load(text)
        except RegistryError as exc:
            raise ConfigError(str(exc)) from None
        path = Path(str(importlib.resources.files(package.__name__) / f"{text}.yaml"))
    data = read_yaml(path)
    module = validate(RobotModule, data, file=str(path))
    return module.model_copy(update={"source": path.resolve()})
