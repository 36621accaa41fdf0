"""How well a dataset covers each joint's range, and whether a joint ratchets (only moves one way).

A free-motion dataset must teach the observer the whole range of every monitored joint: a joint held
on one side (e.g. by a collision margin it can only leave in one direction) would teach one posture.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

BINS = 20  # equal bins over the joint range
MIN_SHARE = 0.002  # a bin counts as covered when it holds this share of the rows
QUARTERS = 4  # the run is split in this many parts, each checked on its own
SWING_MIN = 0.25  # × range: a joint whose largest fall (or rise) from a previous extreme is below ratchets


def joint_coverage(q_d: np.ndarray, lower: float, upper: float, dt: float) -> dict[str, Any]:
    """Coverage figures of one joint's desired positions (rad, in time order)."""
    edges = np.linspace(lower, upper, BINS + 1)

    def covered(values: np.ndarray) -> float:
        counts, _ = np.histogram(np.clip(values, lower, upper), edges)
        return float(np.mean(counts >= MIN_SHARE * max(len(values), 1)))

    step = np.diff(q_d)
    up, down = float(step[step > 0].sum()), float(-step[step < 0].sum())
    moving = step[np.abs(step) > 1e-6]
    reversals = int(np.count_nonzero(np.diff(np.sign(moving)) != 0))
    minutes = len(q_d) * dt / 60.0
    quarters = [covered(part) for part in np.array_split(q_d, QUARTERS)]
    balance = min(up, down) / max(up, down) if max(up, down) > 0 else 0.0
    span = upper - lower
    fall = float(np.max(np.maximum.accumulate(q_d) - q_d)) / span  # largest drop below an earlier peak
    rise = float(np.max(q_d - np.minimum.accumulate(q_d))) / span
    return {
        "covered": covered(q_d),
        "covered_quarters": quarters,
        "min": float(q_d.min()),
        "max": float(q_d.max()),
        "lower": lower,
        "upper": upper,
        "travel_up": up,
        "travel_down": down,
        "balance": balance,  # smaller over larger travel
        "largest_fall": fall,  # × range
        "largest_rise": rise,
        "reversals_per_min": reversals / minutes if minutes > 0 else 0.0,
        "ratchets": bool(min(fall, rise) < SWING_MIN),
    }


def coverage_report(
    frame: Mapping[str, Any] | Any,
    joints: Sequence[str],
    limits: Mapping[str, tuple[float, float]],
    dt: float,
    runs: np.ndarray | None = None,
) -> dict[str, dict[str, Any]]:
    """Per joint :func:`joint_coverage` of the ``q_d.J`` columns; with ``runs`` (one id per row, e.g.
    the worker), the ratchet check holds on each run alone (a jump between runs is no motion)."""
    out = {}
    for j in joints:
        q_d = np.asarray(frame[f"q_d.{j}"], dtype=float)
        figures = joint_coverage(q_d, *limits[j], dt)
        if runs is not None:
            parts = [joint_coverage(q_d[runs == r], *limits[j], dt) for r in np.unique(runs)]
            figures["largest_fall"] = min(p["largest_fall"] for p in parts)
            figures["largest_rise"] = min(p["largest_rise"] for p in parts)
            figures["ratchets"] = any(p["ratchets"] for p in parts)
        out[j] = figures
    return out
