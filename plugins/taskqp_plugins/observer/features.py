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
    at rest), so a row exists from the first cycle on.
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
        self._offset = measurement_offset or 0
        self._kinds = kinds
        self._slot = {kind: i for i, kind in enumerate(kinds)}
        # Row = table.ravel()[_take], the table being (kinds, joints).
        self._take = np.array([self._slot[k] * n + self.arm_joints.index(j) for j, k in parsed], dtype=int)
        self._table = np.zeros((len(kinds), n))
        self._window = max(1, round(SIGN_WINDOW / dt))
        self._depth = max(max(LAGS), self._window, self._offset) + 1  # cycles of history kept
        self._needs_q = "eps_lag" in kinds
        self.reset()

    def reset(self) -> None:
        """Start a new contiguous run (the history is forgotten)."""
        self._count = 0

    def _start(self, q_d: np.ndarray, qdot_d: np.ndarray, tau_d: np.ndarray) -> None:
        depth = self._depth
        self._tau = np.tile(tau_d, (depth, 1))  # ring buffers, row i = cycle (count − i) mod depth
        self._qdot = np.tile(qdot_d, (depth, 1))
        self._q_d = np.tile(q_d, (depth, 1))
        self._tau_sign = np.tile(np.sign(tau_d), (depth, 1))
        self._last_tau_sign = np.sign(tau_d)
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
        if self._count == 0:
            self._start(q_d, qdot_d, tau_d)
        depth, now = self._depth, self._count % self._depth
        self._tau[now] = tau_d
        self._qdot[now] = qdot_d
        self._q_d[now] = q_d
        sign = np.sign(tau_d)
        self._tau_sign[now] = sign
        flipped = (sign != 0) & (sign != self._last_tau_sign) & (self._last_tau_sign != 0)
        self._since_flip = np.where(flipped, 0.0, np.minimum(self._since_flip + self.dt, FLIP_CAP))
        self._last_tau_sign = np.where(sign != 0, sign, self._last_tau_sign)
        vsign = np.sign(qdot_d)
        reversed_ = (vsign != 0) & (vsign != self._last_qdot_sign) & (self._last_qdot_sign != 0)
        self._reversal_q = np.where(reversed_, q_d, self._reversal_q)
        self._last_qdot_sign = np.where(vsign != 0, vsign, self._last_qdot_sign)
        table, slot = self._table, self._slot
        for kind, i in slot.items():
            if kind == "qdot_d":
                table[i] = qdot_d
            elif kind == "qddot_d":
                table[i] = qddot_d
            elif kind == "tau_d":
                table[i] = tau_d
            elif kind.startswith(("tau_d_lag", "qdot_d_lag")):
                base, _, lag = kind.rpartition("_lag")
                past = (self._count - min(int(lag), self._count)) % depth
                table[i] = (self._tau if base == "tau_d" else self._qdot)[past]
            elif kind == "tau_sign_mean":
                rows = min(self._count + 1, self._window)
                table[i] = self._tau_sign[[(self._count - j) % depth for j in range(rows)]].mean(axis=0)
            elif kind == "t_since_tau_flip":
                table[i] = self._since_flip
            elif kind == "travel_since_reversal":
                table[i] = np.abs(q_d - self._reversal_q)
            else:  # eps_lag
                if q_measured is None:
                    raise ValueError("feature eps_lag needs q_measured at every push")
                if self._count >= self._offset:
                    table[i] = self._q_d[(self._count - self._offset) % depth] - q_measured
                else:
                    table[i] = 0.0  # no answered command yet
        self._count += 1
        return table.ravel()[self._take]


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
    rows = len(episode)
    out = np.empty((rows, len(builder.names)))
    offset = builder._offset
    start = 0
    for r in range(rows):
        if r == 0 or episode[r] != episode[r - 1]:
            builder.reset()
            start = r
        measured = cols["q"][r - offset] if r - offset >= start else None
        if builder._needs_q and measured is None:
            measured = cols["q_d"][r]  # unused: eps_lag is 0 until a command has been answered
        out[r] = builder.push(
            cols["q_d"][r], cols["qdot_d"][r], cols["qddot_d"][r], cols["tau_d"][r], measured
        )
    return out
