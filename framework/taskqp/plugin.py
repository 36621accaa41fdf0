"""The plugin contract (mc_rtc's GlobalPlugin).

Lifecycle: constructed from its validated YAML section → ``reset(ctrl)`` at controller start (may be
called again to restart) → each step ``before(ctrl)`` after sensors are read and before the QP, and
``after(ctrl)`` after τ_d is computed and before the command is written. Plugins see the controller
(its state, tasks by name, the datastore) and talk to each other only through the datastore.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

if TYPE_CHECKING:
    from taskqp.controller import Controller
    from taskqp.errors import SolverError


class PluginConfig(BaseModel):
    """Keys every plugin accepts in YAML."""

    model_config = ConfigDict(extra="forbid")

    type: str
    name: str | None = None  # defaults to the type; unique among plugins


class Plugin:
    """Base of all plugins; override what you need."""

    Config: ClassVar[type[PluginConfig]] = PluginConfig

    def __init__(self, config: PluginConfig, controller: Controller) -> None:
        self.config = config
        self.name = config.name or config.type

    def reset(self, ctrl: Controller) -> None:
        """Start (or restart) from the controller's current state."""

    def before(self, ctrl: Controller) -> None:
        """After sensors are read, before tasks and constraints are updated."""

    def after(self, ctrl: Controller) -> None:
        """After q̈_d, q̇_d, q_d, τ_d are computed, before the command is written."""

    def on_solver_failure(self, ctrl: Controller, error: SolverError) -> None:
        """The QP failed this iteration; the controller holds the last command."""

    def log_values(self) -> dict[str, Any]:
        """Scalars added to the log row as ``<plugin name>.<key>`` (called after ``after``); the
        controller reads the keys once, when it opens the log."""
        return {}

    log_into: Callable[[np.ndarray], None] | None = None
    """Optional: writes ``log_values()``'s values, in its key order, into the row's slice ``out``
    (float64), which the controller then calls each step instead of building the dict."""
