"""``check_plugin``: YAML round trip, deterministic runs, and a reset() that restarts, not accumulates."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from taskqp.config import ControllerConfig, controller_schema
from taskqp.controller import Controller
from taskqp.plugin import Plugin
from taskqp.testing._common import build, fail

Run = tuple[np.ndarray, list[dict[str, Any]]]  # q_d per step (rad), log_values() per step


def _run(config: ControllerConfig, cls: type, cfg: Any, name: str, steps: int, resets: int) -> Run:
    ctrl = Controller(config)
    plugin = cls(cfg, ctrl)
    ctrl.plugins.append(plugin)
    ctrl.start()  # the first reset()
    for _ in range(resets - 1):
        plugin.reset(ctrl)
    trajectory, logged = [], []
    try:
        for k in range(steps):
            ctrl.step()
            trajectory.append(ctrl.q_d.copy())
            values = plugin.log_values()
            bad = [key for key, value in values.items() if not isinstance(value, float | int)]
            if bad:
                raise fail(name, "log_values", f"{bad[0]!r} is not a scalar", f"step {k}")
            logged.append(values)
    finally:
        ctrl.stop()
    return np.array(trajectory), logged


def _compare(name: str, check: str, a: Run, b: Run, joints: list[str], tolerance: float) -> None:
    gap = np.abs(a[0] - b[0])
    if gap.size and gap.max() > tolerance:
        k, j = (int(i) for i in np.unravel_index(int(np.argmax(gap)), gap.shape))
        detail = f"q_d of {joints[j]} differs by {gap[k, j]:.3g} rad (tolerance {tolerance:.3g})"
        raise fail(name, check, detail, f"step {k}")
    for k, (x, y) in enumerate(zip(a[1], b[1], strict=True)):
        for key, value in x.items():
            if key not in y or not abs(value - y[key]) <= tolerance:
                detail = f"log_values()[{key!r}] is {value!r} against {y.get(key)!r}"
                raise fail(name, check, detail, f"step {k}")


def check_plugin(
    type_name: str | type[Plugin],
    params: dict[str, Any],
    controller: dict[str, Any],
    *,
    steps: int = 50,
    tolerance: float = 1e-12,
    resets: int = 4,
) -> None:
    """Configure from YAML (and from its own dump, round trip); two controllers built alike give the
    same q_d and log_values() (within ``tolerance``, rad: solvers are deterministic only to rounding);
    a run after ``resets`` reset() calls equals a run after one (reset restarts, never accumulates);
    log values are scalars; a registered type appears in the exported JSON Schema. ``controller`` is
    a controller YAML mapping (kinematic interface by default) without the plugin."""
    cls, cfg = build("plugins", type_name, params)
    name = cfg.type
    assert issubclass(cls, Plugin), f"{cls.__name__} does not derive from taskqp.plugin.Plugin"
    dumped = cfg.model_dump(mode="json", exclude_none=True)
    again = cls.Config.model_validate(dumped)
    if again != cfg:
        raise fail(name, "YAML round trip", f"{cfg} → {again}", "the config")
    assert not controller.get("plugins"), (
        "pass the controller without plugins: check_plugin adds the one checked"
    )
    config = ControllerConfig.model_validate(controller)
    joints = Controller(config).robot.joint_names
    once = _run(config, cls, cfg, name, steps, 1)
    _compare(name, "deterministic", once, _run(config, cls, cfg, name, steps, 1), joints, tolerance)
    several = _run(config, cls, cfg, name, steps, resets)
    _compare(
        name,
        f"reset() restarts (a run after {resets} resets against one after 1)",
        once,
        several,
        joints,
        tolerance,
    )
    if isinstance(type_name, str) and f'"const": "{name}"' not in json.dumps(controller_schema()):
        raise fail(name, "JSON Schema", "the type is missing", "controller_schema()")
