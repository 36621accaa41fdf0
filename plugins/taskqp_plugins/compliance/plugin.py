"""``compliance``: comply the joints a contact observer flags (Bolotnikova et al., Humanoids 2018, Eq. 1).

For each joint whose residual r is flagged (|r| ≥ δ, read from ``<observer>.contact``), the posture
task's reference is overridden by

    q_target(t) = q_d(t−1) − K_c r + K_v q̇_d(t−1)

built on the *desired* state (the measured q would let the gravity sag accumulate into the target). K_c
= K_v = 0 stops the joint where it is commanded: stop on contact. ``stiffness`` sets the posture task's
gain on the joints held (critically damped): how fast they follow the target, or brake. The paper
switched back at once when the flag dropped; here a joint keeps its last target for ``dwell`` s after
its last flagged step, then blends back to the generator's (moving) reference over ``blend`` s with a
quintic smoothstep (zero slope and curvature at both ends), and is released. The plugin reads the
observer's keys that were published after the previous step's QP, so its position in the YAML does not
matter; nor does the generator's: it writes the reference, this plugin only overrides (see
``tasks/posture.py``).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.plugin import Plugin, PluginConfig
from taskqp_plugins.motion.sequence import posture_task

NonNegative = Annotated[float, Field(ge=0)]


class JointGains(BaseModel):
    model_config = ConfigDict(extra="forbid")

    K_c: NonNegative  # rad of target per rad of residual
    K_v: NonNegative  # s: rad of target per rad/s of q̇_d


def table_i() -> dict[str, JointGains]:
    """The gains of the paper's Table I (its second experiment) for the four main left-arm joints."""
    return {
        "LShoulderPitch": JointGains(K_c=17.0, K_v=0.08),
        "LShoulderRoll": JointGains(K_c=5.0, K_v=0.02),
        "LElbowYaw": JointGains(K_c=5.0, K_v=0.02),
        "LElbowRoll": JointGains(K_c=17.0, K_v=0.02),
    }


class ComplianceConfig(PluginConfig):
    task: str = "posture"  # the posture task whose reference is overridden
    observer: str = "contact_observer"  # datastore prefix of the observer's keys
    gains: dict[str, JointGains] = Field(default_factory=table_i)  # complied joints; all K 0: stop
    dwell: NonNegative | None = 0.3  # s a joint keeps its target after its last contact; None: forever
    blend: NonNegative = 0.5  # s to blend back to the reference after the dwell; 0: switch at once
    # 1/s², the posture task's gain on a joint while this plugin holds it (critically damped): how fast
    # the arm follows Eq. 1's target, or stops; None: the task's own
    stiffness: NonNegative | None = None


FREE, CONTACT, DWELL, BLEND = 0, 1, 2, 3  # per-joint phase, logged as <name>.phase.<joint>


def smoothstep(s: np.ndarray) -> np.ndarray:
    """Quintic 10s³ − 15s⁴ + 6s⁵ on [0, 1]: 0 → 1 with zero first and second derivatives at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class Compliance(Plugin):
    Config = ComplianceConfig

    def __init__(self, config: ComplianceConfig, controller: Controller) -> None:
        super().__init__(config, controller)
        self.cfg = config
        self.task = posture_task(controller, config.task)
        self.joints = list(config.gains)
        self.indices = np.array(
            [controller.robot.joint_index(j, loc=("gains", j)) for j in self.joints], dtype=int
        )
        self.K_c = np.array([g.K_c for g in config.gains.values()])
        self.K_v = np.array([g.K_v for g in config.gains.values()])
        n = len(self.joints)
        self.phase = np.zeros(n, dtype=int)
        self.held = np.zeros(n)  # rad, the last target set in contact
        self.last_contact = np.full(n, -np.inf)  # s, controller time of the last flagged step
        self._columns = np.zeros(n, dtype=int)  # of our joints in the observer's arrays
        self.contacts = 0  # joint-level contact onsets since start
        self._log_keys = [f"phase.{j}" for j in self.joints] + ["contacts"]  # made once: logged every step

    def reset(self, ctrl: Controller) -> None:
        prefix, store = self.cfg.observer, ctrl.datastore
        key = f"{prefix}.joints"
        if key not in store:
            raise ConfigError(
                f"no observer publishes {key!r}: add a contact_observer plugin (or set 'observer')",
                loc=("observer",),
            )
        monitored = list(store.get(key, tuple))
        missing = [j for j in self.joints if j not in monitored]
        if missing:
            raise ConfigError(
                f"joints {missing} are not monitored by {prefix!r} ({monitored})", loc=("gains",)
            )
        self._columns = np.array([monitored.index(j) for j in self.joints], dtype=int)
        self.task.release(self.indices)
        self.phase[:] = FREE
        self.last_contact[:] = -np.inf
        self.contacts = 0

    def before(self, ctrl: Controller) -> None:
        store, prefix = ctrl.datastore, self.cfg.observer
        flagged = store.get(f"{prefix}.contact", np.ndarray)[self._columns]
        if not np.count_nonzero(flagged) and not np.count_nonzero(self.phase != FREE):
            # Idle: every joint stays FREE (its last contact, if any, is past dwell + blend), as below.
            self.task.release(self.indices)
            return
        r = store.get(f"{prefix}.residual", np.ndarray)[self._columns]
        idx = self.indices
        # Eq. 1, on the desired state of the previous step (ctrl.q_d is still q_d(t−1) here).
        target = ctrl.q_d[idx] - self.K_c * r + self.K_v * ctrl.qdot_d[idx]
        self.contacts += int(np.count_nonzero(flagged & (self.phase != CONTACT)))
        self.held[flagged] = target[flagged]
        self.last_contact[flagged] = ctrl.time
        since = ctrl.time - self.last_contact
        dwell = np.inf if self.cfg.dwell is None else self.cfg.dwell
        blend = self.cfg.blend
        in_blend = ~flagged & (since >= dwell) & (since < dwell + blend)
        self.phase[:] = np.where(
            flagged, CONTACT, np.where(since < dwell, DWELL, np.where(in_blend, BLEND, FREE))
        )
        share = np.ones(len(idx))
        share[in_blend] = 1.0 - smoothstep((since[in_blend] - dwell) / blend)
        engaged = self.phase != FREE
        self.task.override(idx[engaged], self.held[engaged], share[engaged], self.cfg.stiffness)
        self.task.release(idx[~engaged])

    def log_values(self) -> dict[str, float]:
        values = np.empty(len(self._log_keys))
        self.log_into(values)
        return dict(zip(self._log_keys, values.tolist(), strict=True))

    def log_into(self, out: np.ndarray) -> None:
        """log_values()'s values (each joint's phase, then contacts) into ``out``, without the dict."""
        out[:-1] = self.phase
        out[-1] = self.contacts
