"""YAML reading and pydantic validation with errors of the form ``file: key.path: reason``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from taskqp.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file; a missing file or a syntax error becomes a :class:`ConfigError`."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError("file not found", file=str(path)) from None
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror}", file=str(path)) from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{where}invalid YAML: {problem}", file=str(path)) from None


def _first_error(exc: ValidationError) -> tuple[tuple[str | int, ...], str]:
    err = exc.errors(include_url=False)[0]
    loc = tuple(err["loc"])
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    return loc, msg


def _non_finite(value: Any, loc: tuple[str | int, ...] = ()) -> tuple[tuple[str | int, ...], float] | None:
    """The key path and value of the first inf or NaN in a validated (dumped) model, if any."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (loc, value)
    if isinstance(value, dict):
        items: Any = value.items()
    elif isinstance(value, list | tuple):
        items = enumerate(value)
    else:
        return None
    for key, child in items:
        found = _non_finite(child, (*loc, key))
        if found is not None:
            return found
    return None


def require_finite(model: BaseModel, *, file: str | None = None, prefix: Sequence[str | int] = ()) -> None:
    """Refuse inf and NaN anywhere in a validated model: pydantic's float fields accept them (and the
    strings "inf", "nan"), and one would reach the QP as an unsolvable or NaN row, or the simulator
    as a NaN state. Untyped sections (``dict[str, Any]``) are walked too."""
    found = _non_finite(model.model_dump(mode="python", by_alias=True))
    if found is not None:
        where, value = found
        raise ConfigError(f"must be a finite number, got {value}", file=file, loc=(*prefix, *where))


def validate(model: type[M], data: Any, *, file: str | None = None, prefix: Sequence[str | int] = ()) -> M:
    """Validate ``data`` against ``model``, every number in it finite; the first error is raised as a
    :class:`ConfigError`. Every YAML the project reads (controller, robot module, simulator, scenario,
    each typed section) passes here."""
    try:
        out = model.model_validate(data)
    except ValidationError as exc:
        loc, msg = _first_error(exc)
        raise ConfigError(msg, file=file, loc=(*prefix, *loc)) from None
    require_finite(out, file=file, prefix=prefix)
    return out
