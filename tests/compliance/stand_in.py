"""Test-only stand-ins that publish the observer contract's datastore keys (docs: observer-contract).

They are not observers: ``ScriptedResidual`` publishes a residual given as a function of time (to
check the compliance law's arithmetic on the kinematic robot, whose q always equals q_d), and
``RawResidual`` publishes the raw tracking error r = q_d − q (the raw-threshold baseline) so that
compliance runs on the simulated robot before the real ``contact_observer`` plugin exists.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from taskqp.controller import Controller
from taskqp.plugin import Plugin, PluginConfig

ARM = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")
DELTA = np.deg2rad(2.5)  # rad, the paper's threshold


class _Publisher(Plugin):
    def __init__(self, controller: Controller, joints: Sequence[str], delta: float) -> None:
        super().__init__(PluginConfig(type="stand_in", name="contact_observer"), controller)
        self.indices = np.array([controller.robot.joint_index(j) for j in joints], dtype=int)
        store = controller.datastore
        store.make("contact_observer.joints", tuple(joints))
        store.make("contact_observer.delta", float(delta))
        self.r = store.make("contact_observer.residual", np.zeros(len(joints)))
        self.flags = store.make("contact_observer.contact", np.zeros(len(joints), dtype=bool))
        self.delta = delta

    def publish(self, r: np.ndarray) -> None:
        self.r[:] = r
        np.greater_equal(np.abs(r), self.delta, out=self.flags)


class ScriptedResidual(_Publisher):
    def __init__(
        self, controller: Controller, residual: Callable[[float], np.ndarray], joints: Sequence[str] = ARM
    ) -> None:
        super().__init__(controller, joints, DELTA)
        self.residual = residual

    def after(self, ctrl: Controller) -> None:
        self.publish(self.residual(ctrl.time))


class RawResidual(_Publisher):
    def __init__(self, controller: Controller, joints: Sequence[str] = ARM) -> None:
        super().__init__(controller, joints, DELTA)

    def after(self, ctrl: Controller) -> None:
        self.publish(ctrl.q_d[self.indices] - ctrl.q_measured[self.indices])
