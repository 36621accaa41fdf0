"""``contact_observer``: the paper's contact observer inside the control loop (Sec. III, Algorithm 1).

Each step, after τ_d is computed (``after``), the plugin feeds what the controller has — q_d, q̇_d, q̈_d,
τ_d of the arm joints — to the one :class:`FeatureBuilder`, predicts ε_exp for that command with the
compiled models (:mod:`.predict`), and keeps it until the encoder reading that answers the command
arrives, ``offset`` = latency + 1 cycles later. Then ε = q_d − q, r = ε − ε_exp, and contact is
|r| ≥ δ per joint. Direction is sign(r) (a push that raises q makes r negative), intensity |r|.
A model with a spread (``xgboost+history``, :mod:`.models`) raises that joint's threshold to
max(δ, κ · spread) for the commands whose free-motion error it cannot predict (``spread: false``: δ).

``sequential`` adds Page's CUSUM test (Biometrika 1954) per joint and sign: a residual beyond a low
threshold θ = max(δ_s, κ_s · spread) accumulates its excess, S⁺ ← S⁺ + (r − θ) dt and S⁻ ← S⁻ +
(−r − θ) dt, each kept in [0, 2h], and contact is also flagged while S⁺ or S⁻ exceeds h. A push too
weak to lift |r| to δ but held for a few hundred ms is flagged; a free-motion error as large but
brief is not. The cap bounds how long the flag outlasts the push (h / (θ − |r|) at most). Published
as ``evidence`` = max(S⁺, S⁻) / h. With ``pooled`` (the default) the test weighs the joints together:
a push on a link loads every joint up the chain, while a free-motion misprediction is mostly one
joint's, so when the joints' evidences sum past 1 every joint with some evidence is flagged (one past
1 is then flagged too); ``pooled: false`` flags each joint on its own evidence past 1.

With ``median_window`` W > 1 the flag (and the published r) use the median of the last W residuals:
it rejects isolated spikes but delays a step response by about W/2 cycles (W = 50, the authors' later
code, costs ~300 ms at 12 ms).

A gap — a state the controller never answered (its ``seq`` jumps), or a command the robot did not
apply on the cycle after its state (``Sensors.extra["last_applied_seq"]``, where the interface reports
it) — breaks the pairing: the commands kept before it answer no reading after it, and the arm moved
on a held reference the model never saw, then caught up. The observer then publishes nothing (ε,
ε_exp, r at 0, as at start) until ``offset`` regular cycles pair again, and flags no contact
(``held_off``) until the link has been regular for as many cycles as the gap lasted, and at least
``settle_cycles``: the longer the arm was off its commands, the longer its catching up (a further gap
meanwhile never shortens the wait).

``kind: raw`` is the raw-threshold baseline (ε_exp = 0) and needs no model directory. ``models`` is a
directory, or the name of a model set shipped with the package (``models: pepper``: trained by
``taskqp observer train --paper-defaults`` on the default simulator, see :mod:`.shipped`).
"""

from __future__ import annotations

from typing import Annotated

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.plugin import Plugin, PluginConfig
from taskqp_plugins.observer import models, shipped
from taskqp_plugins.observer.features import FeatureBuilder, measurement_offset
from taskqp_plugins.observer.models import Kind
from taskqp_plugins.observer.predict import JointModels

PAPER_JOINTS = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"]
Degrees = Annotated[float, Field(gt=0)]


class SequentialConfig(BaseModel):
    """The CUSUM test beside the threshold (see the module docstring). The defaults were chosen by
    scripts/tune_sequential.py (``--median-window 3``, as the experiments run it) on
    threshold_calibration's free motion (false alarms) and guided_compliance's stiff-arm pushes of
    seeds 5–14, not the seeds docs/experiments.md reports."""

    model_config = ConfigDict(extra="forbid")

    delta_deg: Degrees = 0.2  # deg: δ_s, the least residual that accumulates
    kappa: Annotated[float, Field(ge=0)] = 5.0  # κ_s: θ's multiple of the spread (models with one)
    h_deg_s: Degrees = 0.1  # deg·s: the accumulated excess that flags contact
    pooled: bool = True  # flag on the joints' evidences summed (see the module docstring)


class ContactObserverConfig(PluginConfig):
    kind: Kind = "xgboost"  # model family; raw: ε_exp = 0, no models needed
    models: str | None = None  # a directory written by `taskqp observer train`, or a shipped set: pepper
    joints: list[str] | None = None  # monitored joints (default: the card's; raw: the paper's four)
    features: dict[str, list[str]] | None = None  # expected features per joint: the card must match
    # deg, contact threshold |r| ≥ δ: one for every joint, or one per monitored joint
    delta_deg: Degrees | dict[str, Degrees] = 2.5
    median_window: Annotated[int, Field(ge=1, le=500)] = 1  # samples; 1 = no filter
    latency_cycles: Annotated[int, Field(ge=0)] | None = None  # default: the card's; raw: 1
    settle_cycles: Annotated[int, Field(ge=0)] = 10  # least regular cycles after a gap before flagging
    spread: bool = True  # threshold max(δ, κ · spread) where the card has a spread model; false: δ
    sequential: SequentialConfig | None = None  # also flag persistent small residuals (CUSUM); None: off


@numba.njit("void(f8[:], f8[:], f8[:], b1[:], f8[:], f8, f8, f8[:], f8[:])", cache=True)
def _log_into(
    residual: np.ndarray,
    eps: np.ndarray,
    eps_expected: np.ndarray,
    contact: np.ndarray,
    delta: np.ndarray,
    held_off: float,
    gaps: float,
    evidence: np.ndarray,
    out: np.ndarray,
) -> None:
    """Per joint r, eps, eps_exp, contact (0/1), delta, then held_off, gaps and the ``evidence`` given
    (none without the CUSUM test), into ``out`` (compiled: the log asks every step)."""
    n = residual.shape[0]
    for i in range(n):
        out[5 * i] = residual[i]
        out[5 * i + 1] = eps[i]
        out[5 * i + 2] = eps_expected[i]
        out[5 * i + 3] = 1.0 if contact[i] else 0.0
        out[5 * i + 4] = delta[i]
    out[5 * n] = held_off
    out[5 * n + 1] = gaps
    for i in range(evidence.shape[0]):
        out[5 * n + 2 + i] = evidence[i]


class ContactObserver(Plugin):
    """Publishes ``contact_observer.*`` in the datastore and ``<name>.r.J`` etc. in the log."""

    Config = ContactObserverConfig

    def __init__(self, config: ContactObserverConfig, controller: Controller) -> None:
        super().__init__(config, controller)
        self.cfg = config
        robot = controller.robot
        if config.kind == "raw":
            self.joints = list(config.joints or PAPER_JOINTS)
            latency = 1 if config.latency_cycles is None else config.latency_cycles
            self.builder: FeatureBuilder | None = None
            self.compiled: JointModels | None = None
            self._k: np.ndarray | None = None  # κ per joint when a spread model sets the threshold
            arm: list[str] = []
        else:
            self.joints, latency, arm = self._load(config, controller)
        self.offset = measurement_offset(latency)
        self._mon = np.array(
            [robot.joint_index(j, loc=("joints", i)) for i, j in enumerate(self.joints)], int
        )
        self._arm = np.array([robot.joint_index(j, loc=("models",)) for j in arm], int)
        n = len(self.joints)
        self._delta = np.radians(self._thresholds(config.delta_deg))  # rad, δ per monitored joint
        self.delta = self._delta.copy()  # rad, the threshold of the reading just flagged
        # Ring buffers over the last `offset` commands: q_d and ε_exp of the command each reading answers.
        self._qd_hist = np.zeros((self.offset, n))
        self._exp_hist = np.zeros((self.offset, n))
        self._thr_hist = np.tile(self._delta, (self.offset, 1))
        self._spread_hist = np.zeros((self.offset, n))  # rad, the spread of the command (0: no model)
        self._sums = np.zeros((2, n))  # rad·s: the CUSUM sums S⁺, S⁻
        self.evidence = np.zeros(n)  # max(S⁺, S⁻) / h
        self._r_hist = np.zeros((config.median_window, n))
        self.residual = np.zeros(n)  # rad, after the median filter
        self.eps = np.zeros(n)  # rad
        self.eps_expected = np.zeros(n)  # rad
        self.contact = np.zeros(n, dtype=bool)
        store = controller.datastore
        prefix = "contact_observer"
        store.make(f"{prefix}.joints", tuple(self.joints))
        store.make(f"{prefix}.residual", self.residual)
        store.make(f"{prefix}.eps", self.eps)
        store.make(f"{prefix}.eps_expected", self.eps_expected)
        store.make(f"{prefix}.contact", self.contact)
        store.make(f"{prefix}.delta", self.delta)
        self.held_off = np.zeros((), dtype=bool)  # True while no contact is flagged after a gap
        store.make(f"{prefix}.held_off", self.held_off)
        store.make(f"{prefix}.evidence", self.evidence)
        self._count = 0
        self._run = 0  # cycles since the start or the last gap
        self._seq = -1  # of the state answered last
        self._regular_seq = 0  # of the last state that came without a gap
        self._hold = 0  # cycles held off after the last gap
        self.gaps = 0  # states that came after a gap, since the start
        # The log's keys, made once (the log asks every step), in _log_into's order.
        kinds = ("r", "eps", "eps_exp", "contact", "delta")
        self._log_keys = [f"{kind}.{j}" for j in self.joints for kind in kinds] + ["held_off", "gaps"]
        self._logged_evidence = np.zeros(0)  # what the log takes of the evidence: none without the test
        if config.sequential is not None:
            self._logged_evidence = self.evidence
            self._log_keys += [f"evidence.{j}" for j in self.joints]
        self.log_into(np.empty(len(self._log_keys)))  # compile (or load the cache) now, not in the loop

    def _load(
        self, config: ContactObserverConfig, controller: Controller
    ) -> tuple[list[str], int, list[str]]:
        if config.models is None:
            raise ConfigError(
                f"kind {config.kind!r} needs 'models' (a directory from `taskqp observer train`, or a "
                f"shipped set: {', '.join(shipped.names())})",
                loc=("models",),
            )
        root = shipped.resolve(config.models)
        try:
            found = models.families(root)
        except ConfigError as exc:
            raise ConfigError(str(exc), loc=("models",)) from None
        if config.kind not in found:
            raise ConfigError(
                f"{root} has no {config.kind!r} models (has: {', '.join(found)})", loc=("kind",)
            )
        directory = found[config.kind]
        try:
            card, fitted = models.load(directory)
        except ConfigError as exc:
            raise ConfigError(str(exc), loc=("models",)) from None
        where = directory / models.CARD
        joints = list(config.joints or card.joints)
        missing = [j for j in joints if j not in fitted]
        if missing:
            raise ConfigError(f"{where} has no model for {missing} (has: {card.joints})", loc=("joints",))
        if abs(card.dt - controller.dt) > 1e-9:
            raise ConfigError(
                f"{where}: trained at dt = {card.dt} s, the controller runs at {controller.dt} s",
                loc=("models",),
            )
        if config.latency_cycles is not None and config.latency_cycles != card.latency_cycles:
            raise ConfigError(
                f"{where}: trained with latency {card.latency_cycles} cycles, "
                f"configured {config.latency_cycles}",
                loc=("latency_cycles",),
            )
        for j in joints:
            expected = (config.features or {}).get(j)
            if expected is not None and expected != fitted[j].features:
                raise ConfigError(
                    f"{where}: the {j} model uses features {fitted[j].features}, the configuration "
                    f"expects {expected}",
                    loc=("features", j),
                )
            if fitted[j].kind != config.kind:
                raise ConfigError(
                    f"{where}: the {j} model is {fitted[j].kind!r}, not {config.kind!r}", loc=("kind",)
                )
        unknown = [a for a in card.arm_joints if a not in controller.robot.joint_names]
        if unknown:
            raise ConfigError(
                f"{where}: features use joints {unknown} the robot does not have", loc=("models",)
            )
        union = list(dict.fromkeys(n for j in joints for n in fitted[j].features))
        try:
            self.builder = FeatureBuilder(
                union, card.arm_joints, card.dt, measurement_offset=measurement_offset(card.latency_cycles)
            )
        except ValueError as exc:
            raise ConfigError(f"{where}: {exc}", loc=("models",)) from None
        chosen = [fitted[j] for j in joints]
        k = models.spread_k(chosen)
        self._k = k if config.spread and k.any() else None
        self.compiled = models.compile_models(chosen, union, spread=self._k is not None)
        self.compiled.predict_row(np.zeros(len(union)))  # compile (or load the cache) now, not in the loop
        return joints, card.latency_cycles, list(card.arm_joints)

    def _thresholds(self, delta_deg: float | dict[str, float]) -> np.ndarray:
        if not isinstance(delta_deg, dict):
            return np.full(len(self.joints), delta_deg)
        unknown = sorted(set(delta_deg) - set(self.joints))
        if unknown:
            raise ConfigError(f"not monitored: {unknown} (monitored: {self.joints})", loc=("delta_deg",))
        missing = [j for j in self.joints if j not in delta_deg]
        if missing:
            raise ConfigError(f"no threshold for {missing}", loc=("delta_deg",))
        return np.array([delta_deg[j] for j in self.joints])

    def reset(self, ctrl: Controller) -> None:
        self._count = self._run = self._hold = self.gaps = 0
        self.held_off[...] = False
        if self.builder is not None:
            self.builder.reset()
        for a in (
            self._qd_hist,
            self._exp_hist,
            self._r_hist,
            self._spread_hist,
            self._sums,
            self.evidence,
            self.residual,
            self.eps,
            self.eps_expected,
        ):
            a[:] = 0.0
        self._thr_hist[:] = self._delta
        self.delta[:] = self._delta
        self.contact[:] = False

    def _gap(self, ctrl: Controller) -> bool:
        """Whether a gap precedes this step's state (never at the first step)."""
        sensors = ctrl.sensors
        assert sensors is not None
        seq, previous, self._seq = sensors.seq, self._seq, sensors.seq
        applied = sensors.extra.get("last_applied_seq", seq - 1)  # interfaces that do not say: on time
        gap = self._count > 0 and (seq != previous + 1 or applied != seq - 1)
        if not gap:
            self._regular_seq = seq
        return gap

    def after(self, ctrl: Controller) -> None:
        if self._gap(ctrl):
            self.gaps += 1
            # A gap during a hold-off does not shorten it: the arm may still be catching up.
            self._hold = max(self.cfg.settle_cycles, self._seq - self._regular_seq, self._hold - self._run)
            self._run = 0
            for a in (self.residual, self.eps, self.eps_expected, self._sums, self.evidence):
                a[:] = 0.0
            self.delta[:] = self._delta
            self.contact[:] = False
        k, slot = self._run, self._count % self.offset
        n = len(self.joints)
        threshold = self._delta
        spread: np.ndarray | float = 0.0  # rad; no spread model: the CUSUM's θ = δ_s
        if self.builder is not None and self.compiled is not None:
            a = self._arm
            row = self.builder.push(
                ctrl.q_d[a], ctrl.qdot_d[a], ctrl.qddot_d[a], ctrl.tau_d[a], ctrl.q_measured[a]
            )
            out = self.compiled.predict_row(row)
            expected: np.ndarray | float = out[:n]
            if self._k is not None:
                spread = out[n:]
                threshold = np.maximum(self._delta, self._k * spread)
        else:
            expected = 0.0
        self.held_off[...] = k < self._hold
        if k >= self.offset:  # the reading just read answers the command of step k − offset (this slot)
            self.eps[:] = self._qd_hist[slot] - ctrl.q_measured[self._mon]
            self.eps_expected[:] = self._exp_hist[slot]
            r = self.eps - self.eps_expected
            w = self.cfg.median_window
            if w > 1:
                self._r_hist[(k - self.offset) % w] = r
                r = np.median(self._r_hist[: min(k - self.offset + 1, w)], axis=0)
            self.residual[:] = r
            self.delta[:] = self._thr_hist[slot]
            np.greater_equal(np.abs(r), self.delta, out=self.contact)
            if self.cfg.sequential is not None:
                self._accumulate(r, self._spread_hist[slot], ctrl.dt)
            if self.held_off:
                self.contact[:] = False
                self._sums[:] = 0.0  # a catching-up arm is no evidence
                self.evidence[:] = 0.0
        self._qd_hist[slot] = ctrl.q_d[self._mon]
        self._exp_hist[slot] = expected
        self._thr_hist[slot] = threshold
        self._spread_hist[slot] = spread
        self._count += 1
        self._run += 1

    def _accumulate(self, r: np.ndarray, spread: np.ndarray, dt: float) -> None:
        """One CUSUM step on r (rad) at the command's spread (rad); flags the joints whose sum is past h."""
        cfg = self.cfg.sequential
        assert cfg is not None
        h = np.radians(cfg.h_deg_s)  # rad·s
        theta = np.maximum(np.radians(cfg.delta_deg), cfg.kappa * spread)
        sums = self._sums
        sums[0] += (r - theta) * dt
        sums[1] -= (r + theta) * dt
        np.clip(sums, 0.0, 2.0 * h, out=sums)
        np.max(sums, axis=0, out=self.evidence)
        self.evidence /= h
        if not cfg.pooled:
            self.contact |= self.evidence > 1.0
        elif self.evidence.sum() > 1.0:
            self.contact |= self.evidence > 0.0

    def log_values(self) -> dict[str, float]:
        """Per joint r, eps, eps_exp, contact (0/1) and delta (rad: the threshold the flag used, for
        readers), then held_off (0/1), gaps and, with the CUSUM test, each joint's evidence."""
        values = np.empty(len(self._log_keys))
        self.log_into(values)
        return dict(zip(self._log_keys, values.tolist(), strict=True))

    def log_into(self, out: np.ndarray) -> None:
        """log_values()'s values into ``out``, without the dict (the log asks every step)."""
        _log_into(
            self.residual,
            self.eps,
            self.eps_expected,
            self.contact,
            self.delta,
            float(self.held_off),
            float(self.gaps),
            self._logged_evidence,
            out,
        )
