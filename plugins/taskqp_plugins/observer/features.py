"""The one feature path of the contact observer: collection, training and the runtime plugin all use it.

A feature is named ``"J.kind"``: arm joint ``J`` and one of :data:`KINDS`. The paper's candidates
(Sec. III-B) are the desired velocity, acceleration and torque of every arm joint; the history kinds
tell what instantaneous features cannot: which side of the backlash gap the gear sits on (recent sign
of τ_d, time and impulse since it flipped, travel since the last velocity reversal) and lagged desired
values.

Alignment (docs/observer.md): the controller's answer to state k is used by the robot during cycle
k + L (L = ``latency_cycles`` from the robot's ``info``), so the first encoder reading that shows it is
the one of state k + L + 1 (:func:`measurement_offset`). ε[k] = q_d[k] − encoder[k + L + 1]; at step k the
newest known ε is ``eps_lag`` = q_d[k − L − 1] − encoder[k].

Every kind is computed by one compiled kernel (:func:`_advance`), fed one cycle at a time by the runtime
plugin (:meth:`FeatureBuilder.push`) and a whole dataset at a time by :func:`feature_matrix`: the same
code, so the two agree bit for bit, and a dataset's features cost a few ms per 10,000 rows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numba
import numpy as np

INSTANT_KINDS = ("qdot_d", "qddot_d", "tau_d")  # the paper's candidates
LAGS = (2, 4, 8)  # cycles: 24, 48, 96 ms at 12 ms
HISTORY_KINDS = (
    *(f"{base}_lag{n}" for base in ("tau_d", "qdot_d") for n in LAGS),
    "tau_sign_mean",  # mean sign of τ_d over the last 100 ms
    "t_since_tau_flip",  # s since τ_d last changed sign, capped at FLIP_CAP
    "tau_impulse",  # N·m·s, ∫ τ_d dt since τ_d last changed sign: how far the gear has crossed the gap
    "travel_since_reversal",  # rad of q_d since q̇_d last changed sign
    "move_since_reversal",  # rad, signed q_d − q_d at the last reversal: the side the gear was last driven to
    "tau_d_ema",  # N·m, τ_d through a first-order low-pass of EMA_TAU: the demand sustained (saturation)
    "eps_lag",  # rad, the newest measured ε (causal: q_d[k − L − 1] − encoder[k])
)
KINDS = (*INSTANT_KINDS, *HISTORY_KINDS)
SIGN_WINDOW = 0.1  # s, tau_sign_mean
FLIP_CAP = 1.0  # s: longer since a flip carries no more information, and keeps the feature bounded
EMA_TAU = 0.25  # s, time constant of tau_d_ema
_K = {kind: i for i, kind in enumerate(KINDS)}  # row of each kind in the kernel's (kinds, joints) table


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


@numba.njit(cache=True, nogil=True)
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@numba.njit(cache=True, nogil=True)
def _advance(start, q_d, qdot_d, qddot_d, tau_d, q_meas, lags, window, offset, dt, alpha, buf, state, out):
    """Feature tables of consecutive cycles (rows of the inputs, arm-joint columns), into ``out``
    (rows, kinds, joints). ``start[r]`` begins a new run at row r; ``state[0, 0]`` carries the cycle
    count of the current run between calls. ``buf`` (4, depth, joints): ring buffers of τ_d, q̇_d, q_d
    and sign(τ_d), row c mod depth holding cycle c; ``state`` rows: count, Σ sign(τ_d) over the
    window, last nonzero sign of τ_d, last nonzero sign of q̇_d, s since the τ_d flip, impulse since
    it, q_d at the last reversal, the low-passed τ_d (gain ``alpha`` per cycle). History before a
    run's first cycle equals that cycle (at rest)."""
    depth, n = buf.shape[1], buf.shape[2]
    c = int(state[0, 0])
    for r in range(q_d.shape[0]):
        if start[r]:
            c = 0
        now = c % depth
        if c == 0:
            for j in range(n):
                s = _sign(tau_d[r, j])
                for d in range(depth):
                    buf[0, d, j] = tau_d[r, j]
                    buf[1, d, j] = qdot_d[r, j]
                    buf[2, d, j] = q_d[r, j]
                    buf[3, d, j] = s
                state[1, j] = 0.0
                state[2, j] = s
                state[3, j] = _sign(qdot_d[r, j])
                state[4, j] = FLIP_CAP
                state[5, j] = 0.0
                state[6, j] = q_d[r, j]
                state[7, j] = tau_d[r, j]
        o = out[r]
        for j in range(n):
            buf[0, now, j] = tau_d[r, j]
            buf[1, now, j] = qdot_d[r, j]
            buf[2, now, j] = q_d[r, j]
            o[0, j] = qdot_d[r, j]
            o[1, j] = qddot_d[r, j]
            o[2, j] = tau_d[r, j]
            for i in range(lags.shape[0]):
                back = (c - min(lags[i], c)) % depth
                o[3 + i, j] = buf[0, back, j]
                o[3 + lags.shape[0] + i, j] = buf[1, back, j]
            k = 3 + 2 * lags.shape[0]  # tau_sign_mean, then the kinds after it in KINDS order
            s = _sign(tau_d[r, j])
            if c >= window:  # the sign leaving the window
                state[1, j] -= buf[3, (c - window) % depth, j]
            buf[3, now, j] = s
            state[1, j] += s
            o[k, j] = state[1, j] / min(c + 1, window)
            state[4, j] = min(state[4, j] + dt, FLIP_CAP)
            state[5, j] += tau_d[r, j] * dt
            if s * state[2, j] < 0.0:
                state[4, j] = 0.0
                state[5, j] = tau_d[r, j] * dt
            if s != 0.0:
                state[2, j] = s
            o[k + 1, j] = state[4, j]
            o[k + 2, j] = state[5, j]
            v = _sign(qdot_d[r, j])
            if v * state[3, j] < 0.0:
                state[6, j] = q_d[r, j]
            if v != 0.0:
                state[3, j] = v
            o[k + 3, j] = abs(q_d[r, j] - state[6, j])
            o[k + 4, j] = q_d[r, j] - state[6, j]
            state[7, j] += alpha * (tau_d[r, j] - state[7, j])
            o[k + 5, j] = state[7, j]
            o[k + 6, j] = buf[2, (c - offset) % depth, j] - q_meas[r, j] if c >= offset else 0.0
        c += 1
    state[0, 0] = c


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
        self.needs_q = any(kind == "eps_lag" for _, kind in parsed)
        if self.needs_q and measurement_offset is None:
            raise ValueError("feature eps_lag needs measurement_offset (the robot's latency_cycles + 1)")
        self.measurement_offset = measurement_offset or 0
        # Row = table.ravel()[take], the table being (kinds, joints).
        self.take = np.array([_K[k] * n + self.arm_joints.index(j) for j, k in parsed], dtype=np.int64)
        self._window = max(1, round(SIGN_WINDOW / dt))
        depth = max(max(LAGS), self._window, self.measurement_offset) + 1  # cycles of history kept
        self._buf = np.zeros((4, depth, n))
        self._state = np.zeros((8, n))
        self._alpha = 1.0 - math.exp(-dt / EMA_TAU)
        self._table = np.zeros((1, len(KINDS), n))
        self._no_start = np.zeros(1, dtype=np.bool_)
        self._lags = np.asarray(LAGS, dtype=np.int64)

    def reset(self) -> None:
        """Start a new contiguous run (the history is forgotten)."""
        self._state[0, 0] = 0

    def run(
        self,
        start: np.ndarray,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
        tau_d: np.ndarray,
        q_measured: np.ndarray,
    ) -> np.ndarray:
        """Feature tables (rows, kinds, joints) of consecutive cycles, continuing this builder's run;
        ``start`` (bool per row) begins a new run at that row."""
        out = np.empty((len(start), len(KINDS), len(self.arm_joints)))
        _advance(
            start, q_d, qdot_d, qddot_d, tau_d, q_measured, self._lags, self._window,
            self.measurement_offset, self.dt, self._alpha, self._buf, self._state, out,
        )  # fmt: skip
        return out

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
        if q_measured is None:
            if self.needs_q:
                raise ValueError("feature eps_lag needs q_measured at every push")
            q_measured = q_d
        r = [np.asarray(v, dtype=np.float64)[None] for v in (q_d, qdot_d, qddot_d, tau_d, q_measured)]
        _advance(
            self._no_start, r[0], r[1], r[2], r[3], r[4], self._lags, self._window,
            self.measurement_offset, self.dt, self._alpha, self._buf, self._state, self._table,
        )  # fmt: skip
        return self._table.ravel()[self.take]


def _columns(frame: Any, kind: str, arm_joints: Sequence[str]) -> np.ndarray:
    return np.column_stack([np.asarray(frame[f"{kind}.{j}"], dtype=np.float64) for j in arm_joints])


def feature_matrix(
    frame: Mapping[str, Any] | Any,
    names: Sequence[str],
    arm_joints: Sequence[str],
    dt: float,
    *,
    measurement_offset: int | None = None,
) -> np.ndarray:
    """Rows × features for a dataset (a pyarrow Table or any column mapping of the dataset layout,
    docs/observer.md), with the same kernel as :meth:`FeatureBuilder.push`, reset at every episode.

    ``eps_lag`` needs the encoders of cycle k: in the dataset they are ``q.J`` of row k − offset."""
    builder = FeatureBuilder(names, arm_joints, dt, measurement_offset=measurement_offset)
    episode = np.asarray(frame["episode"])
    n = len(episode)
    start = np.r_[True, episode[1:] != episode[:-1]] if n else np.zeros(0, dtype=np.bool_)
    q_d = _columns(frame, "q_d", arm_joints)
    measured = q_d  # unused unless eps_lag is asked for
    if builder.needs_q:
        offset = builder.measurement_offset
        # the encoders of cycle r are the reading stored with row r − offset, within the episode
        measured = np.empty_like(q_d)
        measured[offset:] = _columns(frame, "q", arm_joints)[: n - offset]
        measured[:offset] = q_d[:offset]  # before: unused (eps_lag 0)
    qdot_d, qddot_d, tau_d = (_columns(frame, k, arm_joints) for k in ("qdot_d", "qddot_d", "tau_d"))
    table = builder.run(start, q_d, qdot_d, qddot_d, tau_d, measured)
    return table.reshape(n, -1)[:, builder.take]
