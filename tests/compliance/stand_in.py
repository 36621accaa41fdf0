"""A test-only publisher of the observer contract's datastore keys and log columns.

Not an observer: ``ScriptedResidual`` publishes a residual given as a function of time, to check the
compliance law's arithmetic on the kinematic robot (whose q always equals q_d, so no observer would
see anything). Everything on the simulated robot uses the real ``contact_observer``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from taskqp.controller import Controller
from taskqp.plugin import Plugin, PluginConfig

ARM = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")
DELTA = np.deg2rad(2.5)  # rad, the paper's threshold


class _Publisher(Plugin):
    def _publish_keys(self, controller: Controller, joints: Sequence[str], delta: float) -> None:
        self.joints = list(joints)
        self.indices = np.array([controller.robot.joint_index(j) for j in joints], dtype=int)
        store = controller.datastore
        store.make(f"{self.name}.joints", tuple(joints))
        store.make(f"{self.name}.delta", np.full(len(joints), delta))  # rad, per joint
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
