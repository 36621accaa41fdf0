"""A realtime loop's cycle schedule, read from the states it sent: lateness and the drift of its phase.

The realtime robot process sends state ``seq`` at its tick ``t0 + (seq + missed)·dt`` (skipped ticks
counted in ``missed``), stamped with ``send_ns`` on the same monotonic clock. A loaded machine only
makes a state later than its tick; a schedule that drifts (next deadline taken from "now", or from
another clock) moves every state, the earliest ones included. So the drift is read off the lower
envelope of the lateness, not off its percentiles, which rise and fall with the load.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog


def lateness_s(seq: np.ndarray, missed: np.ndarray, send_ns: np.ndarray, dt: float) -> np.ndarray:
    """Each state's send time minus its tick (s), relative to the first state's; ``dt`` the cycle (s)."""
    tick = (seq + missed) - (seq[0] + missed[0])  # ticks since the first state, skipped ones included
    return np.asarray((send_ns - send_ns[0]) * 1e-9 - tick * dt, dtype=float)


def phase_drift_us_per_min(minutes: np.ndarray, lateness: np.ndarray) -> float:
    """Slope of the schedule's phase (µs of lateness per minute of run).

    The phase is the line under every state's lateness that is highest at the run's mean time: the
    zero-quantile regression, a linear program. Load lifts some states above it and cannot pull it
    down; the states on time on either side of mid-run hold it, so bursts of load at one end of the
    run do not tilt it as they tilt a fit through percentiles of each part.
    """
    t = np.asarray(minutes, dtype=float)
    y = np.asarray(lateness, dtype=float) * 1e6  # µs
    # Variables (offset a µs, slope b µs/min): maximise a + b·mean(t) subject to a + b·t_i ≤ y_i.
    fit = linprog(
        c=[-1.0, -float(t.mean())],
        A_ub=np.column_stack([np.ones_like(t), t]),
        b_ub=y,
        bounds=[(None, None), (None, None)],
        method="highs",
    )
    if not fit.success:
        raise RuntimeError(f"phase fit failed: {fit.message}")
    return float(fit.x[1])
