"""The experiment metrics on logs whose numbers are known by construction (12 ms rows)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskqp.experiment.kinematics import push_kinematics
from taskqp.experiment.metrics import PushSpec, Settings, contact_metrics, push_metrics, release_metrics
from tests.conftest import robot

DT = 0.012
N = 1000  # rows: 12 s
ARM = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")
SETTINGS = Settings(ARM)  # warm-up 0.5 s, late 0.1 s, settle 0.5 s, torque floor 0.1 N·m


def base_log() -> dict[str, np.ndarray]:
    k = np.arange(N, dtype=float)
    log = {"t": k * DT, "seq": k.copy()}
    for link in ("l_wrist", "LForeArm"):
        log[f"interface.truth.contact.{link}"] = np.zeros(N)
        log[f"interface.truth.external.{link}"] = np.zeros(N)
    for joint in ARM:
        log[f"contact_observer.contact.{joint}"] = np.zeros(N)
        log[f"contact_observer.r.{joint}"] = np.zeros(N)
        log[f"q_d.{joint}"] = np.zeros(N)
    return log


def test_contact_metrics() -> None:
    log = base_log()
    force = log["interface.truth.contact.LForeArm"]
    force[300] = 10.0  # N: the impact at 3.6 s ...
    force[301:] = 4.0  # ... then pressing on to the end
    flag = log["contact_observer.contact.LShoulderPitch"]
    flag[10:12] = 1  # in the warm-up: not counted
    flag[100:103] = 1  # a false detection before the contact
    flag[306:] = 1  # 6 rows after the contact
    log["interface.truth.contact.l_wrist"][500] = np.nan  # a truth that did not arrive
    m = contact_metrics(log, SETTINGS)
    assert m["truth_missing"] == 1.0
    assert m["first_contact_s"] == pytest.approx(3.6)
    assert m["detection_delay_ms"] == pytest.approx(72.0)
    assert m["detections_before_contact"] == 1.0
    assert m["peak_contact_N"] == 10.0
    assert m["final_contact_N"] == 4.0
    assert m["contact_impulse_Ns"] == pytest.approx((10.0 + 699 * 4.0) * DT)  # 33.672 N·s
    assert m["peak_delay_ms"] == 0.0  # the impact
    force[800] = 12.0
    assert contact_metrics(log, SETTINGS)["peak_delay_ms"] == pytest.approx(500 * 12.0)


def test_saturation_and_travel_after_detection() -> None:
    """The actuator saturates 48 ms after the first contact, before the 72 ms detection; q_d of the
    roll goes on by 0.1 rad after the detection."""
    log = base_log()
    log["interface.truth.contact.LForeArm"][300:] = 4.0
    log["contact_observer.contact.LShoulderRoll"][306:] = 1
    effort = np.array([5.4, 2.67, 1.5, 1.5])  # N·m
    for i, joint in enumerate(ARM):
        log[f"interface.truth.tau.{joint}"] = np.full(N, 0.5 * effort[i])
    log["interface.truth.tau.LShoulderRoll"][304:] = -2.67  # at the limit, either sign
    log["interface.truth.tau.LElbowYaw"][100] = 1.5  # before the contact: not counted
    log["q_d.LShoulderRoll"][306:] = np.minimum(np.arange(N - 306) * 0.01, 0.1) + 0.3
    log["q_d.LShoulderPitch"][:] = np.linspace(0.0, 1.0, N)  # moves before and after: 0.694 rad after
    m = contact_metrics(log, SETTINGS, effort)
    assert m["saturation_delay_ms"] == pytest.approx(48.0)
    assert m["travel_after_detection_deg"] == pytest.approx(np.degrees((N - 1 - 306) / (N - 1)))
    log["q_d.LShoulderPitch"][:] = 0.0
    assert contact_metrics(log, SETTINGS, effort)["travel_after_detection_deg"] == pytest.approx(
        np.degrees(0.1)
    )
    log["interface.truth.tau.LShoulderRoll"][304:] = 2.6  # below the limit
    assert math.isnan(contact_metrics(log, SETTINGS, effort)["saturation_delay_ms"])
    assert math.isnan(contact_metrics(log, SETTINGS)["saturation_delay_ms"])


def test_contact_metrics_without_observer_or_contact() -> None:
    log = {k: v for k, v in base_log().items() if not k.startswith("contact_observer.")}
    m = contact_metrics(log, SETTINGS)
    assert math.isnan(m["first_contact_s"]) and math.isnan(m["detection_delay_ms"])
    assert math.isnan(m["detections_before_contact"])
    assert m["peak_contact_N"] == 0.0 and m["contact_impulse_Ns"] == 0.0


def test_push_metrics() -> None:
    log = base_log()
    pushes = [
        PushSpec("l_wrist", (0, 0, 0), (0, 0, 1), onset=5.0, end=6.0),  # rows 417–499
        PushSpec("l_wrist", (0, 0, 0), (0, 1, 0), onset=8.0, end=8.5),  # rows 667–708
    ]
    applied = log["interface.truth.external.l_wrist"]
    applied[417:500] = 10.0
    applied[667:690] = 5.0  # the hand lost the arm at row 690
    roll = log["contact_observer.contact.LShoulderRoll"]
    roll[420:450] = 1  # push 1, 36 ms after its onset
    roll[520:525] = 1  # within the 0.5 s settle after push 1: neither a detection nor a false one
    roll[900:905] = 1  # push-free: a false detection
    log["contact_observer.r.LShoulderRoll"][:] = -0.05
    elbow = log["contact_observer.contact.LElbowRoll"]
    elbow[420:430] = 1  # flagged, but the push loads it below the torque floor: not scored
    torque = np.zeros((N, 4))
    torque[420:440, 1] = 0.5  # r < 0 with τ_ext > 0: correct
    torque[440:450, 1] = -0.5  # r < 0 with τ_ext < 0: wrong
    torque[420:430, 3] = 0.05
    m = push_metrics(log, SETTINGS, pushes, torque, np.array([0.02, -0.01]))
    assert m["pushes"] == 2.0 and m["pushes_with_force"] == 2.0
    assert m["detected_share"] == 0.5
    assert m["detection_delay_ms"] == pytest.approx(36.0)
    assert m["false_detections"] == 1.0
    # push-free: rows 42–999 (t ≥ 0.5 s) minus 417–541 and 667–750 (each push and 0.5 s after)
    free = 958 - 125 - 84
    assert m["free_minutes"] == pytest.approx(free * DT / 60.0)
    assert m["false_per_min"] == pytest.approx(1.0 / (free * DT / 60.0))
    assert m["direction_correct"] == pytest.approx(20 / 30)
    assert m["push_impulse_Ns"] == pytest.approx((83 * 10.0 + 23 * 5.0) * DT)
    assert m["peak_push_N"] == 10.0
    assert m["displacement_mm"] == pytest.approx(5.0)
    assert math.isnan(m["reachable_pushes"])  # no thresholds in the log


def test_pushes_within_reach() -> None:
    """A push is within reach when τ_ext/kp of some joint reaches that joint's δ (logged by the
    observer): push 1 deflects the roll by 0.5/30 rad = 0.95° ≥ δ 0.9°, push 2 the elbow by
    0.2/20 rad = 0.57° < δ 0.6°, push 3 the pitch by 2/40 rad = 2.9° ≥ 2.5°; pushes 1 and 2 are
    detected."""
    log = base_log()
    pushes = [
        PushSpec("l_wrist", (0, 0, 0), (0, 0, 1), onset=2.0, end=3.0),  # rows 167–249
        PushSpec("l_wrist", (0, 0, 0), (0, 1, 0), onset=5.0, end=6.0),  # rows 417–499
        PushSpec("l_wrist", (0, 0, 0), (1, 0, 0), onset=8.0, end=9.0),  # rows 667–749
    ]
    delta = np.radians([2.5, 0.9, 2.5, 0.6])
    for i, joint in enumerate(ARM):
        log[f"contact_observer.delta.{joint}"] = np.full(N, delta[i])
    log["contact_observer.contact.LShoulderRoll"][200:210] = 1
    log["contact_observer.contact.LElbowRoll"][505:507] = 1  # within 0.1 s after push 2
    torque = np.zeros((N, 4))
    torque[180, 1] = 0.5  # one sample is enough
    torque[420:499, 3] = -0.2
    torque[700, 0] = -2.0
    kp = np.array([40.0, 30.0, 20.0, 20.0])  # N·m/rad
    m = push_metrics(log, SETTINGS, pushes, torque, np.zeros(3), 1.0 / kp)
    assert m["detected_share"] == pytest.approx(2 / 3)
    assert m["reachable_pushes"] == 2.0
    assert m["detected_of_reachable"] == 0.5


def test_release_metrics() -> None:
    log = base_log()
    for joint in ARM:
        log[f"compliance.phase.{joint}"] = np.zeros(N)
        log[f"qddot_d.{joint}"] = np.zeros(N)
        log[f"qdot_d.{joint}"] = np.zeros(N)
    phase = log["compliance.phase.LShoulderRoll"]
    phase[100:110] = 1  # contact
    phase[110:135] = 2  # dwell, then free: the episode's window is rows 109–155 (0.25 s after)
    log["qddot_d.LShoulderRoll"][120] = 3.0
    log["qddot_d.LShoulderRoll"][100] = 20.0  # during the contact, before its last sample: not counted
    log["qddot_d.LShoulderRoll"][300] = 9.0  # after the window
    log["qdot_d.LShoulderRoll"][130] = -0.7
    m = release_metrics(log, ARM)
    assert m == {"releases": 1.0, "release_qddot_peak": 3.0, "release_jump": 3.0, "release_qdot_peak": 0.7}


def test_push_kinematics_on_pepper() -> None:
    """An upward 10 N push on the hand of an arm held forward (shoulder pitch 0) loads the shoulder
    pitch negatively (it lifts the arm: Pepper's pitch is positive downwards), and lifting the arm
    moves the hand along the push."""
    pepper = robot("pepper")
    log = base_log()
    q = pepper.default_q.copy()
    pitch = pepper.joint_index("LShoulderPitch")
    q[pitch] = 0.0
    for i, joint in enumerate(pepper.joint_names):
        log[f"interface.truth.q.{joint}"] = np.full(N, q[i])
    log["interface.truth.q.LShoulderPitch"][417:500] = np.linspace(0.0, -0.1, 83)  # the arm lifts
    log["interface.truth.external.l_wrist"][417:500] = 10.0
    push = PushSpec("l_wrist", (0, 0, 0), (0, 0, 1), onset=5.0, end=6.0)
    torque, travel = push_kinematics(pepper, log, [push], ARM)
    assert np.all(torque[:417] == 0) and np.all(torque[500:] == 0)
    assert -3.0 < torque[417, 0] < -1.0  # N·m: 10 N at 0.1–0.3 m from the shoulder
    assert 0.01 < travel[0] < 0.03  # m: 0.1 rad at 0.1–0.3 m
