"""Domain errors. Every user-facing failure is one of these, printed as one line by the CLI."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path


def display_path(path: str | os.PathLike[str]) -> str:
    """A file as every message writes it: relative to the working directory when inside it
    (``etc/demo.yaml``), absolute otherwise; ``..`` resolved either way."""
    try:
        cwd = Path.cwd()
    except OSError:  # the working directory was removed
        return str(path)
    absolute = Path(os.path.normpath(cwd / path))
    return str(absolute.relative_to(cwd)) if absolute.is_relative_to(cwd) else str(absolute)


def format_location(loc: Sequence[str | int]) -> str:
    """Render a key path such as ``("tasks", 1, "stiffness")`` as ``tasks[1].stiffness``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part and all(c.isalnum() or c in "_-" for c in part):
            out += f".{part}" if out else part
        else:  # a key with spaces, dots, newlines or nothing in it: quoted, so the message stays one line
            out += f"[{part!r}]"
    return out or "<root>"


class TaskqpError(Exception):
    """Base of all taskqp errors; ``str(err)`` is a complete one-line message."""


class ConfigError(TaskqpError):
    """Bad input in a YAML file: names the file, the key path and the reason."""

    def __init__(self, reason: str, *, file: str | None = None, loc: Sequence[str | int] = ()) -> None:
        self.file = file
        self.loc = tuple(loc)
        self.reason = reason
        super().__init__(self._render())

    def _render(self) -> str:
        file = display_path(self.file) if self.file else None
        parts = [p for p in (file, format_location(self.loc) if self.loc else None) if p]
        return ": ".join([*parts, self.reason])

    def located(self, *, file: str | None = None, prefix: Sequence[str | int] = ()) -> ConfigError:
        """The same error placed inside a file and under a key prefix."""
        return ConfigError(self.reason, file=self.file or file, loc=(*prefix, *self.loc))


class RegistryError(TaskqpError):
    """A plugin registry problem: unknown name, duplicate provider, broken entry point."""


class SolverError(TaskqpError):
    """The QP could not be solved; carries the problem for inspection."""

    def __init__(self, message: str, problem: object | None = None) -> None:
        self.problem = problem
        super().__init__(message)


class InterfaceError(TaskqpError):
    """The robot interface failed: robot gone, protocol mismatch, timeout."""
