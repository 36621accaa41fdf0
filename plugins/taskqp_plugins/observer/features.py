"""The one feature path of the contact observer: collection, training and the runtime plugin all use it.

A feature is named ``"J.kind"``: arm joint ``J`` and one of :data:`KINDS`. The paper's candidates
(Sec. III-B) are the desired velocity, acceleration and torque of every arm joint; the history kinds
tell what instantaneous features cannot: which side of the backlash gap the gear sits on (recent sign
of τ_d, time since it flipped, travel since the last velocity reversal) and lagged desired values.

Alignment (docs/observer.md): the controller's answer to state k is used by the robot during cycle
k + L (L = ``latency_cycles`` from the robot's ``info``), so the first encoder reading that shows it is
the one of state k + L + 1 (:func:`measurement_offset`). ε[k] = q_d[k] − encoder[k + L + 1]; at step k the
newest known ε is ``eps_lag`` = q_d[k − L − 1] − encoder[k].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

INSTANT_KINDS = ("qdot_d", "qddot_d", "tau_d")  # the paper's candidates
LAGS = (2, 4, 8)  # cycles: 24, 48, 96 ms at 12 ms
HISTORY_KINDS = (
    *(f"{base}_lag{n}" for base in ("tau_d", "qdot_d") for n in LAGS),
    "tau_sign_mean",  # mean sign of τ_d over the last 100 ms
    "t_since_tau_flip",  # s since τ_d last changed sign, capped at FLIP_CAP
    "travel_since_reversal",  # rad of q_d since q̇_d last changed sign
    "eps_lag",  # rad, the newest measured ε (causal: q_d[k − L − 1] − encoder[k])
)
KINDS = (*INSTANT_KINDS, *HISTORY_KINDS)
SIGN_WINDOW = 0.1  # s, tau_sign_mean
FLIP_CAP = 1.0  # s: longer since a flip carries no more information, and keeps the feature bounded


def measurement_offset(latency_cycles: int) -> int:
    """Cycles from a command q_d[k] to the encoder reading that answers it: k + L + 1."""
    if latency_cycles < 0:
        raise ValueError(f"latency_cycles must be ≥ 0, got {latency_cycles}")
    return latency_cycles + 1


def candidate_names(arm_joints: Sequence[str], kinds: Sequence[str] = INSTANT_KINDS) -> list[str]:
    """``"J.kind"`` for every arm joint and kind (the paper's set by default)."""
    return [f"{joint}.{kind}" for joint in arm_joints for kind in kinds]


def parse_name(name: str, arm_joints: Sequence[str]) -> tuple[str, str]:
    """(joint, kind) of a feature name; ValueError naming what is wrong."""
    joint, _, kind = name.rpartition(".")
    if joint not in arm_joints:
        raise ValueError(f"feature {name!r}: {joint!r} is not an arm joint ({', '.join(arm_joints)})")
    if kind not in KINDS:
        raise ValueError(f"feature {name!r}: unknown kind {kind!r} (known: {', '.join(KINDS)})")
    return joint, kind


class FeatureBuilder:
    """Feature rows of one contiguous run, one :meth:`push` per control cycle.

    ``push`` takes arm-joint-ordered vectors of what the controller has at that cycle and returns the
    row in ``names`` order. History before the first push is taken equal to the first values (a robot
    at rest), so a row exists from the first cycle on. Only the history the names need is kept.
    """

    def __init__(
        self,
        names: Sequence[str],
        arm_joints: Sequence[str],
        dt: float,
        *,
        measurement_offset: int | None = None,
    ) -> None:
        self.names = list(names)
        self.arm_joints = list(arm_joints)
        self.dt = dt
        n = len(self.arm_joints)
        parsed = [parse_name(name, self.arm_joints) for name in self.names]
        kinds = sorted({kind for _, kind in parsed}, key=KINDS.index)
        if "eps_lag" in kinds and measurement_offset is None:
            raise ValueError("feature eps_lag needs measurement_offset (the robot's latency_cycles + 1)")
        self.measurement_offset = measurement_offset or 0
        self.needs_q = "eps_lag" in kinds
        slot = {kind: i for i, kind in enumerate(kinds)}
        # Row = table.ravel()[_take], the table being (kinds, joints).
        self._take = np.array([slot[k] * n + self.arm_joints.index(j) for j, k in parsed], dtype=int)
        self._table = np.zeros((len(kinds), n))
        self._rows = {kind: self._table[i] for kind, i in slot.items()}  # views
        self._lags = [
            (kind, kind.startswith("tau"), int(kind.rpartition("_lag")[2]))
            for kind in kinds
            if "_lag" in kind and kind != "eps_lag"
        ]
        self._window = max(1, round(SIGN_WINDOW / dt))
        self._depth = max(max(LAGS), self._window, self.measurement_offset) + 1  # cycles of history kept
        self._kinds = set(kinds)
        self.reset()

    def reset(self) -> None:
        """Start a new contiguous run (the history is forgotten)."""
        self._count = 0

    def _start(self, q_d: np.ndarray, qdot_d: np.ndarray, tau_d: np.ndarray) -> None:
        depth = self._depth
        self._tau = np.tile(tau_d, (depth, 1))  # ring buffers: row c mod depth holds cycle c
        self._qdot = np.tile(qdot_d, (depth, 1))
        self._q_d = np.tile(q_d, (depth, 1))
        sign = np.sign(tau_d)
        self._tau_sign = np.tile(sign, (depth, 1))
        self._sign_sum = np.zeros_like(sign)  # Σ sign(τ_d) over the window, kept as a running sum
        self._last_tau_sign = sign.copy()
        self._last_qdot_sign = np.sign(qdot_d)
        self._since_flip = np.full(len(tau_d), FLIP_CAP)
        self._reversal_q = q_d.copy()

    def push(
        self,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
        tau_d: np.ndarray,
        q_measured: np.ndarray | None = None,
    ) -> np.ndarray:
        """The feature row (float64, ``names`` order) of this cycle; ``q_measured`` (the encoders
        read at this cycle, rad) is needed for ``eps_lag`` only."""
        count = self._count
        if count == 0:
            self._start(q_d, qdot_d, tau_d)
        depth, kinds, rows = self._depth, self._kinds, self._rows
        now = count % depth
        self._tau[now] = tau_d
        self._qdot[now] = qdot_d
        self._q_d[now] = q_d
        if "qdot_d" in kinds:
            rows["qdot_d"][:] = qdot_d
        if "qddot_d" in kinds:
            rows["qddot_d"][:] = qddot_d
        if "tau_d" in kinds:
            rows["tau_d"][:] = tau_d
        for kind, of_tau, lag in self._lags:
            rows[kind][:] = (self._tau if of_tau else self._qdot)[(count - min(lag, count)) % depth]
        if "tau_sign_mean" in kinds or "t_since_tau_flip" in kinds:
            sign = np.sign(tau_d)
            if count >= self._window:  # the sign leaving the window
                self._sign_sum -= self._tau_sign[(count - self._window) % depth]
            self._tau_sign[now] = sign
            self._sign_sum += sign
            if "tau_sign_mean" in kinds:
                np.divide(self._sign_sum, min(count + 1, self._window), out=rows["tau_sign_mean"])
            if "t_since_tau_flip" in kinds:
                since = self._since_flip
                since += self.dt
                np.minimum(since, FLIP_CAP, out=since)
                np.copyto(since, 0.0, where=sign * self._last_tau_sign < 0)  # signs in {−1, 0, 1}
                np.copyto(self._last_tau_sign, sign, where=sign != 0)
                rows["t_since_tau_flip"][:] = since
        if "travel_since_reversal" in kinds:
            vsign = np.sign(qdot_d)
            np.copyto(self._reversal_q, q_d, where=vsign * self._last_qdot_sign < 0)
            np.copyto(self._last_qdot_sign, vsign, where=vsign != 0)
            row = rows["travel_since_reversal"]
            np.subtract(q_d, self._reversal_q, out=row)
            np.abs(row, out=row)
        if "eps_lag" in kinds:
            if q_measured is None:
                raise ValueError("feature eps_lag needs q_measured at every push")
            offset = self.measurement_offset
            if count >= offset:
                rows["eps_lag"][:] = self._q_d[(count - offset) % depth] - q_measured
            else:
                rows["eps_lag"][:] = 0.0  # no answered command yet
        self._count = count + 1
        return self._table.ravel()[self._take]


def _column(frame: Any, name: str) -> np.ndarray:
    return np.asarray(frame[name], dtype=float)


def feature_matrix(
    frame: Mapping[str, Any] | Any,
    names: Sequence[str],
    arm_joints: Sequence[str],
    dt: float,
    *,
    measurement_offset: int | None = None,
) -> np.ndarray:
    """Rows × features for a dataset (a pyarrow Table or any column mapping of the dataset layout,
    docs/observer.md), with the same :class:`FeatureBuilder` as at runtime, reset at every episode.

    ``eps_lag`` needs the encoders of cycle k: in the dataset they are ``q.J`` of row k − offset."""
    builder = FeatureBuilder(names, arm_joints, dt, measurement_offset=measurement_offset)
    cols = {
        kind: np.column_stack([_column(frame, f"{kind}.{j}") for j in arm_joints])
        for kind in ("q_d", "qdot_d", "qddot_d", "tau_d", "q")
    }
    episode = np.asarray(frame["episode"])
    out = np.empty((len(episode), len(builder.names)))
    offset, needs_q = builder.measurement_offset, builder.needs_q
    starts = np.r_[True, episode[1:] != episode[:-1]] if len(episode) else np.zeros(0, dtype=bool)
    start = 0
    q = cols["q"]
    rows = zip(cols["q_d"], cols["qdot_d"], cols["qddot_d"], cols["tau_d"], strict=True)
    for r, (q_d, qdot_d, qddot_d, tau_d) in enumerate(rows):
        if starts[r]:
            builder.reset()
            start = r
        # the encoders of cycle r are the reading stored with row r − offset; before: unused (eps_lag 0)
        measured = (q[r - offset] if r - offset >= start else q_d) if needs_q else None
        out[r] = builder.push(q_d, qdot_d, qddot_d, tau_d, measured)
    return out
