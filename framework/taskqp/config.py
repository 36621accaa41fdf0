"""Controller YAML → validated pydantic models, and the JSON Schema editors validate against.

Every section with a ``type:`` (tasks, constraints, plugins, interface) is validated by the model
of the class registered under that type, so third-party plugins get the same checking and the same
``file: key.path: reason`` errors as the built-ins.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, create_model

from taskqp.errors import ConfigError, RegistryError
from taskqp.registry import registry
from taskqp.solver.backends import SolverConfig
from taskqp.yamlio import read_yaml, validate


class LogConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    path: str | None = None  # Parquet file; relative paths are relative to the working directory
    flush_every: int = Field(500, gt=0)  # iterations per Parquet row group


class ControllerConfig(BaseModel):
    """The top level of a controller YAML; typed sections stay dicts until their class validates them."""

    model_config = ConfigDict(extra="forbid")

    robot: str  # registered name or module YAML path (relative to this file)
    timestep: float = Field(0.012, gt=0)  # s; 12 ms is Pepper's DCM cycle
    integration: Literal["open_loop", "closed_loop"] = "open_loop"  # open loop: from the desired state
    duration: float | None = Field(None, gt=0)  # s; None: until stopped
    # Share of steps the solver may fail (command held) before `taskqp run` exits with code 1.
    max_failed_share: float = Field(0.05, ge=0, le=1)
    interface: dict[str, Any] = {"type": "kinematic"}
    solver: SolverConfig = SolverConfig()
    tasks: list[dict[str, Any]] = []
    constraints: list[dict[str, Any]] = []
    plugins: list[dict[str, Any]] = []
    log: LogConfig = LogConfig()


SECTIONS = {"tasks": "tasks", "constraints": "constraints", "plugins": "plugins"}


def entry_class(kind: str, data: Any, *, file: str | None, loc: tuple[str | int, ...]) -> type:
    """The class registered for ``data['type']`` in registry ``kind``."""
    if not isinstance(data, dict):
        raise ConfigError("expected a mapping with a 'type' key", file=file, loc=loc)
    if "type" not in data:
        raise ConfigError("missing 'type'", file=file, loc=loc)
    try:
        cls: type = registry(kind).load(str(data["type"]))
    except RegistryError as exc:
        raise ConfigError(str(exc), file=file, loc=(*loc, "type")) from None
    return cls


def validate_entry(kind: str, data: Any, *, file: str | None, loc: tuple[str | int, ...]) -> tuple[type, Any]:
    """(class, validated config) for one typed section; every number in it finite."""
    cls: Any = entry_class(kind, data, file=file, loc=loc)
    return cls, validate(cls.Config, data, file=file, prefix=loc)


def load_controller_config(path: str | Path) -> tuple[ControllerConfig, str]:
    """Parse and validate the top level; returns the config and the file name for later errors."""
    file = str(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError("expected a mapping at the top level", file=file)
    config = validate(ControllerConfig, data, file=file)
    for section in SECTIONS:  # every typed section, before anything heavy is loaded
        for i, entry in enumerate(getattr(config, section)):
            validate_entry(section, entry, file=file, loc=(section, i))
    validate_entry("interfaces", config.interface, file=file, loc=("interface",))
    return config, file


def robot_reference(config: ControllerConfig, file: str | None) -> str:
    """``robot:`` as :func:`taskqp.robot.model.load_robot` takes it: a registered name, or a module
    path, a relative one taken from the controller file's folder (the config keeps it as written)."""
    robot = config.robot
    if file is not None and robot.endswith((".yaml", ".yml")) and not Path(robot).is_absolute():
        return str(Path(file).parent / robot)
    return robot


def resolved_config(config: ControllerConfig, file: str | None = None) -> dict[str, Any]:
    """The whole configuration with every default filled in: what the controller will actually use."""
    out = config.model_dump(mode="json")
    for section in SECTIONS:
        out[section] = [
            validate_entry(section, entry, file=file, loc=(section, i))[1].model_dump(mode="json")
            for i, entry in enumerate(getattr(config, section))
        ]
    out["interface"] = validate_entry("interfaces", config.interface, file=file, loc=("interface",))[
        1
    ].model_dump(mode="json")
    return out


def _tagged_union(kind: str) -> Any:
    """A discriminated union of every registered config of ``kind``, tagged by ``type``."""
    members = []
    for entry in registry(kind).entries():
        base = entry.load().Config
        tag: Any = Literal[entry.name]
        members.append(create_model(f"{base.__name__}_{entry.name}", __base__=base, type=(tag, ...)))
    if not members:
        return dict[str, Any]
    if len(members) == 1:
        return members[0]
    return Annotated[Union[tuple(members)], Field(discriminator="type")]  # noqa: UP007


def controller_schema() -> dict[str, Any]:
    """JSON Schema of the controller YAML with every registered task, constraint, plugin, interface."""
    fields: dict[str, Any] = {"interface": (_tagged_union("interfaces"), {"type": "kinematic"})}
    for section in SECTIONS:
        fields[section] = (list[_tagged_union(section)], [])  # type: ignore[misc]
    model = create_model("TaskqpController", __base__=ControllerConfig, **fields)
    schema = model.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema
