"""Test-only stand-ins that publish the observer contract's datastore keys and log columns.

They are not observers: ``ScriptedResidual`` publishes a residual given as a function of time (to
check the compliance law's arithmetic on the kinematic robot, whose q always equals q_d), and
``RawResidual`` publishes the raw tracking error r = q_d − q, thresholded at δ (the raw-threshold
baseline), so that compliance and the experiments run on the simulated robot before the real
``contact_observer`` plugin exists. ``install_raw_observer`` registers the latter under that name
through a real entry point (a dist-info), as a third party would.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from taskqp.controller import Controller
from taskqp.plugin import Plugin, PluginConfig

ARM = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")
DELTA = np.deg2rad(2.5)  # rad, the paper's threshold


class RawResidualConfig(PluginConfig):
    kind: Literal["raw"] = "raw"  # the contract's raw-threshold observer: ε_exp = 0
    joints: list[str] = Field(default_factory=lambda: list(ARM))
    delta_deg: float = 2.5


class _Publisher(Plugin):
    def _publish_keys(self, controller: Controller, joints: Sequence[str], delta: float) -> None:
        self.joints = list(joints)
        self.indices = np.array([controller.robot.joint_index(j) for j in joints], dtype=int)
        store = controller.datastore
        store.make(f"{self.name}.joints", tuple(joints))
        store.make(f"{self.name}.delta", float(delta))
        self.r = store.make(f"{self.name}.residual", np.zeros(len(joints)))
        self.flags = store.make(f"{self.name}.contact", np.zeros(len(joints), dtype=bool))
        self.delta = delta

    def reset(self, ctrl: Controller) -> None:
        self.r[:] = 0.0
        self.flags[:] = False

    def publish(self, r: np.ndarray) -> None:
        self.r[:] = r
        np.greater_equal(np.abs(r), self.delta, out=self.flags)

    def log_values(self) -> dict[str, float]:
        values = {f"r.{j}": float(v) for j, v in zip(self.joints, self.r, strict=True)}
        values |= {f"contact.{j}": float(f) for j, f in zip(self.joints, self.flags, strict=True)}
        return values


class ScriptedResidual(_Publisher):
    def __init__(
        self, controller: Controller, residual: Callable[[float], np.ndarray], joints: Sequence[str] = ARM
    ) -> None:
        super().__init__(PluginConfig(type="scripted", name="contact_observer"), controller)
        self._publish_keys(controller, joints, DELTA)
        self.residual = residual

    def after(self, ctrl: Controller) -> None:
        self.publish(self.residual(ctrl.time))


class RawResidual(_Publisher):
    """Test-only stand-in for contact_observer's kind raw: r = q_d − q, same step, no latency alignment."""

    Config = RawResidualConfig

    def __init__(self, config: RawResidualConfig, controller: Controller) -> None:
        super().__init__(config, controller)
        self._publish_keys(controller, config.joints, np.deg2rad(config.delta_deg))

    def after(self, ctrl: Controller) -> None:
        self.publish(ctrl.q_d[self.indices] - ctrl.q_measured[self.indices])


def install_raw_observer(root: Path) -> Path:
    """A dist-info under ``root`` registering ``RawResidual`` as the plugin type ``contact_observer``
    (the contract's raw-threshold kind) through a real entry point; put ``root`` on ``sys.path`` or
    ``PYTHONPATH``. Only until the real ``contact_observer`` is installed: both would be a registry
    error (a name registered twice)."""
    info = root / "taskqp_test_stand_in-1.0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: taskqp-test-stand-in\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[taskqp.plugins]\ncontact_observer = tests.compliance.stand_in:RawResidual\n"
    )
    return root
