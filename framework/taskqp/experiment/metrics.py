"""Metrics of one experiment run, from its log: what really happened comes from the ``truth`` columns
(contact and applied forces, true joint angles), what the robot believed from the observer's columns.

Conventions: a *detection* is a sample where any monitored joint's ``<observer>.contact.<joint>`` is 1;
a *detection event* its rising edge. A push lasts from its scripted onset to its end in the robot's
time (the log's ``seq`` × timestep); what it applied is read from ``interface.truth.external.*`` (a
pressing hand may apply nothing for part of a push, once the arm has got away). The residual
r = ε − ε_exp has the sign of q_d − q, so a push that drives a joint positive (τ_ext > 0) makes r < 0:
the direction is correct when sign(r) = −sign(τ_ext). The displacement along a push includes the arm's
own motion meanwhile; with directions uniform on the sphere that part averages out over pushes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

TRUTH = "interface.truth."
NAN = math.nan
SATURATED = 0.999  # share of the effort limit at which an actuator counts as saturated


@dataclass(frozen=True)
class PushSpec:
    """Where, when and in which direction a scripted push pressed (its force is read from truth)."""

    link: str
    point: tuple[float, float, float]  # m, link frame
    direction: tuple[float, float, float]  # unit, world frame
    onset: float  # s, robot time
    end: float  # s, robot time


def windows(log: Columns, pushes: Sequence[PushSpec]) -> list[tuple[int, int]]:
    """[start, stop) sample ranges of the pushes, by the robot cycle each row answers."""
    t = np.asarray(log["t"], dtype=float)
    dt = float(t[1] - t[0])
    robot_time = np.asarray(log["seq"], dtype=float) * dt if "seq" in log else t
    return [
        (int(np.searchsorted(robot_time, p.onset - 1e-9)), int(np.searchsorted(robot_time, p.end - 1e-9)))
        for p in pushes
    ]


@dataclass(frozen=True)
class Settings:
    monitored: Sequence[str]  # joints the observer flags
    observer: str = "contact_observer"  # log prefix of the observer's columns
    warmup: float = 0.5  # s at the start left out of every count (the controller settles)
    late: float = 0.1  # s after a push ends within which a detection still counts for it
    settle: float = 0.5  # s after a push or a contact not counted as push-free motion
    torque_floor: float = 0.1  # N·m: joints a push loads less are left out of the direction score


Columns = Mapping[str, np.ndarray]


def _links(log: Columns, kind: str) -> list[str]:
    prefix = f"{TRUTH}{kind}."
    return [c[len(prefix) :] for c in log if c.startswith(prefix)]


def segments(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges where ``mask`` is true."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def summed(log: Columns, kind: str, n: int) -> np.ndarray:
    """N, summed over links; a row whose truth did not arrive (NaN) counts as 0 (see ``truth_missing``)."""
    total = np.zeros(n)
    for link in _links(log, kind):
        total += np.nan_to_num(np.asarray(log[f"{TRUTH}{kind}.{link}"], dtype=float))
    return total


def flags(log: Columns, s: Settings) -> np.ndarray | None:
    """(samples, joints) bool: the observer's flags, None when no observer ran."""
    names = [f"{s.observer}.contact.{j}" for j in s.monitored]
    if not all(n in log for n in names):
        return None
    return np.stack([np.asarray(log[n]) > 0.5 for n in names], axis=1)


def contact_metrics(log: Columns, s: Settings, effort: np.ndarray | None = None) -> dict[str, float]:
    """Contact with the surroundings (e.g. the person's back): first contact, detection delay, forces.

    ``effort``: the monitored joints' effort limits (N·m); with it, ``saturation_delay_ms`` is the time
    from the first contact to the first row where a monitored joint's true actuator torque reaches its
    limit: past it the arm presses with all it has, and no reaction can lower that force any more.
    ``peak_delay_ms``: from the first contact to the peak force. ``travel_after_detection_deg``: how
    far q_d still went (largest over monitored joints) after the
    detection: a stop that is not prompt presses on with what it adds to the tracking error.
    """
    t = np.asarray(log["t"], dtype=float)
    dt = float(t[1] - t[0])
    force = summed(log, "contact", len(t))  # N, summed over links
    touching = force > 0.0
    missing = np.zeros(len(t), dtype=bool)
    for link in _links(log, "contact"):
        missing |= np.isnan(np.asarray(log[f"{TRUTH}contact.{link}"], dtype=float))
    out = {
        "truth_missing": float(missing.sum()),  # rows whose truth did not arrive in time
        "first_contact_s": NAN,
        "detection_delay_ms": NAN,
        "detections_before_contact": NAN,
        "peak_contact_N": float(force.max()),
        "final_contact_N": float(force[t >= t[-1] - 0.25].mean()),
        "contact_impulse_Ns": float(force.sum() * dt),
        "peak_delay_ms": NAN,
        "saturation_delay_ms": NAN,
        "travel_after_detection_deg": NAN,
    }
    flagged = flags(log, s)
    if flagged is not None:
        anyflag: np.ndarray = np.any(flagged, axis=1) & (t >= s.warmup)
        first = int(np.argmax(touching)) if touching.any() else len(t)
        out["detections_before_contact"] = float(len(segments(anyflag[:first])))
    if touching.any():
        first = int(np.argmax(touching))
        out["first_contact_s"] = float(t[first])
        out["peak_delay_ms"] = float((int(np.argmax(force)) - first) * dt * 1e3)
        if flagged is not None:
            later = np.flatnonzero(np.any(flagged, axis=1)[first:])
            if later.size:
                out["detection_delay_ms"] = float(later[0] * dt * 1e3)
                q_d = np.stack([np.asarray(log[f"q_d.{j}"], dtype=float) for j in s.monitored], axis=1)
                detected = first + int(later[0])
                travel = np.abs(q_d[detected:] - q_d[detected]).max()
                out["travel_after_detection_deg"] = float(np.degrees(travel))
        if effort is not None:
            tau = np.stack([np.asarray(log[f"{TRUTH}tau.{j}"], dtype=float) for j in s.monitored], axis=1)
            saturated = np.flatnonzero(np.any(np.abs(tau[first:]) >= SATURATED * effort, axis=1))
            if saturated.size:
                out["saturation_delay_ms"] = float(saturated[0] * dt * 1e3)
    return out


def false_detections(log: Columns, s: Settings, spans: Sequence[tuple[int, int]] = ()) -> dict[str, float]:
    """Flag onsets (any monitored joint) in push-free motion: no push (``spans``, see :func:`windows`),
    no contact, not within ``settle`` after either, past the warm-up; and the minutes of that motion."""
    t = np.asarray(log["t"], dtype=float)
    dt = float(t[1] - t[0])
    busy = summed(log, "contact", len(t)) > 0.0
    for start, stop in spans:
        busy[start : min(len(t), stop + round(s.settle / dt))] = True
    free = ~busy & (t >= s.warmup)
    minutes = float(free.sum() * dt / 60.0)
    out = {"free_minutes": minutes, "false_detections": NAN, "false_per_min": NAN}
    flagged = flags(log, s)
    if flagged is not None:
        anyflag = np.any(flagged, axis=1)
        rising = np.flatnonzero(anyflag & ~np.concatenate([[False], anyflag[:-1]]))
        false = int(np.count_nonzero(free[rising]))
        out["false_detections"] = float(false)
        out["false_per_min"] = false / minutes if minutes > 0 else NAN
    return out


def push_metrics(
    log: Columns,
    s: Settings,
    pushes: Sequence[PushSpec],
    torque: np.ndarray | None = None,
    displacement: np.ndarray | None = None,
    deflection_per_torque: np.ndarray | None = None,
) -> dict[str, float]:
    """Pushes (applied forces): share detected, delay, false detections per minute of push-free motion,
    direction correctness, impulse, displacement.

    ``torque``: (samples, monitored joints) true external joint torque τ_ext = Jᵀf (N·m) from truth;
    ``displacement``: per push, m of the push point along the push over the push (see ``kinematics``);
    ``deflection_per_torque``: per monitored joint, rad per N·m of the position loop at rest (1/kp). With
    it and the thresholds the observer logged (``<observer>.delta.<joint>``, rad), a push is *within
    reach* when, at some sample, τ_ext / kp of a joint is at least its δ: what the push would deflect
    a still arm by. ``reachable_pushes`` counts them, ``detected_of_reachable`` is the share of those
    detected; a push out of reach can still be detected through the arm's dynamics, or not at all.
    """
    t = np.asarray(log["t"], dtype=float)
    dt = float(t[1] - t[0])
    applied = summed(log, "external", len(t))  # N
    spans = windows(log, pushes)
    flagged = flags(log, s)
    out: dict[str, float] = {
        "pushes": float(len(spans)),
        "pushes_with_force": float(sum(applied[a:b].max(initial=0.0) > 0.0 for a, b in spans)),
        "push_impulse_Ns": float(applied.sum() * dt),
        "peak_push_N": float(applied.max()) if len(t) else NAN,
        "displacement_mm": float(np.mean(displacement) * 1e3)
        if displacement is not None and len(pushes)
        else NAN,
    }
    out.update(false_detections(log, s, spans))
    if flagged is None:
        out.update(detected_share=NAN, detection_delay_ms=NAN, direction_correct=NAN)
        return out
    late = round(s.late / dt)
    anyflag: np.ndarray = np.any(flagged, axis=1)
    first_hits = [np.flatnonzero(anyflag[a : min(len(t), b + late)])[:1] for a, b in spans]
    delays = [float(h[0]) * dt * 1e3 for h in first_hits if h.size]
    out["detected_share"] = len(delays) / len(spans) if spans else NAN
    out["detection_delay_ms"] = float(np.median(delays)) if delays else NAN
    if torque is not None:
        residual = np.stack([np.asarray(log[f"{s.observer}.r.{j}"]) for j in s.monitored], axis=1)
        during = np.zeros(len(t), dtype=bool)
        for start, stop in spans:
            during[start:stop] = True
        scored = flagged & during[:, None] & (np.abs(torque) >= s.torque_floor)
        correct = np.sign(residual) == -np.sign(torque)
        out["direction_correct"] = float(correct[scored].mean()) if scored.any() else NAN
    else:
        out["direction_correct"] = NAN
    out["reachable_pushes"] = out["detected_of_reachable"] = NAN
    delta_columns = [f"{s.observer}.delta.{j}" for j in s.monitored]
    if torque is not None and deflection_per_torque is not None and all(c in log for c in delta_columns):
        delta = np.stack([np.asarray(log[c], dtype=float) for c in delta_columns], axis=1)
        reach = np.abs(torque) * deflection_per_torque >= delta
        reachable = [np.any(reach[a:b]) for a, b in spans]
        out["reachable_pushes"] = float(sum(reachable))
        chosen = [h.size > 0 for h, r in zip(first_hits, reachable, strict=True) if r]
        out["detected_of_reachable"] = float(np.mean(chosen)) if chosen else NAN
    return out


def release_metrics(log: Columns, joints: Sequence[str], compliance: str = "compliance") -> dict[str, float]:
    """How the compliance law hands a joint back to its reference, from ``<compliance>.phase.<joint>``
    (0 free, 1 contact, 2 dwell, 3 blend): per episode (a run of non-free samples), the peaks from its
    last contact sample to 0.25 s after it ends of |q̈_d| (rad/s²), |Δq̈_d| per step (rad/s²) and |q̇_d|
    (rad/s); medians over the episodes of all joints."""
    t = np.asarray(log["t"], dtype=float)
    dt = float(t[1] - t[0])
    tail = round(0.25 / dt)
    peaks: list[tuple[float, float, float]] = []
    for joint in joints:
        column = f"{compliance}.phase.{joint}"
        if column not in log:
            continue
        phase = np.asarray(log[column])
        qddot, qdot = np.asarray(log[f"qddot_d.{joint}"]), np.asarray(log[f"qdot_d.{joint}"])
        jump = np.abs(np.diff(qddot, prepend=qddot[0]))
        for start, stop in segments(phase > 0.5):
            contact = np.flatnonzero(phase[start:stop] == 1)
            if not contact.size or stop + tail > len(t):
                continue
            window = slice(start + int(contact[-1]), stop + tail)
            peaks.append(
                (
                    float(np.abs(qddot[window]).max()),
                    float(jump[window].max()),
                    float(np.abs(qdot[window]).max()),
                )
            )
    if not peaks:
        return {"releases": 0.0, "release_qddot_peak": NAN, "release_jump": NAN, "release_qdot_peak": NAN}
    acc, jump_, vel = np.median(np.asarray(peaks), axis=0)
    return {
        "releases": float(len(peaks)),
        "release_qddot_peak": float(acc),
        "release_jump": float(jump_),
        "release_qdot_peak": float(vel),
    }
