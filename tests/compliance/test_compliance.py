"""The compliance plugin on the kinematic robot: Eq. 1's values, stop on contact, who owns the posture
target, the transition back to the generator's reference, and its configuration errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.plugin import Plugin, PluginConfig
from taskqp.tasks.posture import PostureTask
from tests.compliance.stand_in import ARM, ScriptedResidual
from tests.conftest import robot

DT = 0.012
CONTACT = (0.6, 1.2)  # s, while the scripted residual is flagged
PUSH = np.deg2rad([-4.0, 3.0, 0.0, -5.0])  # rad, r on the four arm joints (LElbowYaw below δ)
SEQUENCE = {
    "type": "posture_sequence",
    "waypoints": [
        {"at": 0.0, "target": {"LShoulderPitch": 0.9, "LShoulderRoll": 0.3, "LElbowRoll": -0.5}},
        {"at": 0.9, "target": {"LShoulderPitch": 0.2, "LShoulderRoll": 0.6, "LElbowRoll": -1.0}},
    ],
}


def push(t: float) -> np.ndarray:
    return PUSH if CONTACT[0] <= t < CONTACT[1] else np.zeros(4)


class Probe(Plugin):
    """Records what the posture task tracks this step (every plugin's before has run by ``after``)."""

    def __init__(self, controller: Controller) -> None:
        super().__init__(PluginConfig(type="probe"), controller)
        self.task = controller.tasks["posture"]
        assert isinstance(self.task, PostureTask)
        self.rows: list[dict[str, np.ndarray]] = []

    def after(self, ctrl: Controller) -> None:
        self.rows.append(
            {
                "tracked": self.task.tracked().copy(),
                "reference": self.task.target.copy(),
                "q_d": ctrl.q_d.copy(),
                "qdot_d": ctrl.qdot_d.copy(),
                "qddot_d": ctrl.qddot_d.copy(),
            }
        )

    def series(self, key: str) -> np.ndarray:
        return np.array([row[key] for row in self.rows])


def run(plugins: list[dict[str, Any]], seconds: float = 3.0, residual: Any = push) -> Probe:
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": DT,
            "tasks": [{"type": "posture", "stiffness": 20.0}],
            "constraints": [{"type": "joint_limits"}],
            "plugins": plugins,
        }
    )
    ctrl = Controller(config, robot=robot("pepper"))
    probe = Probe(ctrl)
    ctrl.plugins[:0] = [ScriptedResidual(ctrl, residual)]
    ctrl.plugins.append(probe)
    ctrl.run(seconds)
    return probe


def arm() -> np.ndarray:
    return np.array([robot("pepper").joint_index(j) for j in ARM])


def test_contact_target_is_eq_1_on_the_desired_state() -> None:
    """q_target(t) = q_d(t−1) − K_c r + K_v q̇_d(t−1) on each flagged joint, with Table I's gains."""
    probe = run([SEQUENCE, {"type": "compliance"}], seconds=1.5)
    K_c, K_v = np.array([17.0, 5.0, 5.0, 17.0]), np.array([0.08, 0.02, 0.02, 0.02])
    t = np.arange(len(probe.rows)) * DT
    tracked, q_d, qdot_d = (
        probe.series("tracked")[:, arm()],
        probe.series("q_d")[:, arm()],
        probe.series("qdot_d")[:, arm()],
    )
    # the residual published after step k−1 (time t[k−1]) is read in step k
    steps = np.flatnonzero((t[:-1] >= CONTACT[0]) & (t[:-1] < CONTACT[1])) + 1
    assert len(steps) == 50
    flagged = np.abs(PUSH) >= np.deg2rad(2.5)
    expected = q_d[steps - 1] - K_c * PUSH + K_v * qdot_d[steps - 1]
    np.testing.assert_allclose(tracked[steps][:, flagged], expected[:, flagged], atol=1e-12)
    # the unflagged joint (LElbowYaw, |r| < δ) keeps following the generator's reference
    reference = probe.series("reference")[:, arm()]
    np.testing.assert_array_equal(tracked[steps][:, ~flagged], reference[steps][:, ~flagged])


def test_zero_gains_stop_the_arm_where_it_is_commanded() -> None:
    stop = {"type": "compliance", "dwell": None, "gains": {j: {"K_c": 0, "K_v": 0} for j in ARM}}
    stopped, free = run([SEQUENCE, stop]), run([SEQUENCE])
    t = np.arange(len(stopped.rows)) * DT
    pitch = robot("pepper").joint_index("LShoulderPitch")
    onset = int(np.searchsorted(t, CONTACT[0])) + 1
    q_stop, q_free = stopped.series("q_d")[:, pitch], free.series("q_d")[:, pitch]
    moving = abs(free.series("qdot_d")[onset, pitch])
    assert moving > 0.3  # rad/s: the contact comes while the arm moves to the second waypoint
    # it brakes within the posture task's damping (a few 0.1 s) and stays, without a contact any more
    assert abs(stopped.series("qdot_d")[-1, pitch]) < 1e-3
    assert abs(q_stop[-1] - q_stop[onset]) < 0.1
    assert abs(q_free[-1] - 0.2) < 0.02 and abs(q_stop[-1] - 0.2) > 0.3


def test_a_stiffer_hold_stops_the_arm_sooner() -> None:
    """compliance ``stiffness``: the posture gain on held joints; K_c = K_v = 0 then brakes the joint with
    2√k of damping instead of the task's, so q_d coasts less far past the contact."""
    zero = {j: {"K_c": 0, "K_v": 0} for j in ARM}
    coasts = []
    for stiffness in (None, 400.0):
        stop = {"type": "compliance", "dwell": None, "gains": zero, "stiffness": stiffness}
        probe = run([SEQUENCE, stop], seconds=1.6)
        t = np.arange(len(probe.rows)) * DT
        pitch = robot("pepper").joint_index("LShoulderPitch")
        onset = int(np.searchsorted(t, CONTACT[0])) + 1
        q_d = probe.series("q_d")[:, pitch]
        coasts.append(float(np.max(np.abs(q_d[onset:] - q_d[onset]))))  # rad
    # critical damping from v: the joint coasts v / D; D = 2√20 ≈ 8.9 against 2√400 = 40 (4.5× shorter)
    assert coasts[0] > 0.02 and coasts[1] < coasts[0] / 3.0, coasts


@pytest.mark.parametrize("generator", ["sequence", "random"])
def test_target_ownership_does_not_depend_on_plugin_order(generator: str) -> None:
    """The generator writes the reference, compliance overrides: either YAML order, the same motion;
    and the reference keeps moving underneath (the random generator draws set-points in contact)."""
    motion = (
        SEQUENCE
        if generator == "sequence"
        else {"type": "random_posture", "joints": list(ARM), "hold": [0.2, 0.4], "seed": 3}
    )
    comply = {"type": "compliance"}
    first, last = run([comply, motion]), run([motion, comply])
    np.testing.assert_array_equal(first.series("q_d"), last.series("q_d"))
    t = np.arange(len(first.rows)) * DT
    during = (t > CONTACT[0] + DT) & (t < CONTACT[1])
    tracked, reference = first.series("tracked")[:, arm()], first.series("reference")[:, arm()]
    assert np.all(np.abs(tracked[during][:, 0] - reference[during][:, 0]) > 1e-3)  # overridden
    np.testing.assert_array_equal(tracked[-1], reference[-1])  # released: back on the reference
    if generator == "random":
        assert len({tuple(r) for r in reference[during]}) > 1  # set-points drawn while overridden


class Sweep(Plugin):
    """A generator with feed-forward: LShoulderPitch's reference moves at 0.5 rad/s, with ref_velocity."""

    def __init__(self, controller: Controller) -> None:
        super().__init__(PluginConfig(type="sweep"), controller)
        self.task = controller.tasks["posture"]
        self.joint = controller.robot.joint_index("LShoulderPitch")
        self.start = 0.0

    def reset(self, ctrl: Controller) -> None:
        self.start = float(ctrl.q_d[self.joint])

    def before(self, ctrl: Controller) -> None:
        assert isinstance(self.task, PostureTask)
        self.task.target[self.joint] = self.start - 0.5 * ctrl.time
        self.task.ref_velocity[self.joint] = -0.5


def test_an_overridden_joint_drops_the_generators_feed_forward() -> None:
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "tasks": [{"type": "posture", "stiffness": 20.0}],
            "constraints": [{"type": "joint_limits"}],
            "plugins": [
                {"type": "compliance", "dwell": None, "gains": {j: {"K_c": 0, "K_v": 0} for j in ARM}}
            ],
        }
    )
    ctrl = Controller(config, robot=robot("pepper"))
    probe = Probe(ctrl)
    ctrl.plugins[:0] = [Sweep(ctrl), ScriptedResidual(ctrl, push)]
    ctrl.plugins.append(probe)
    ctrl.run(1.5)
    pitch = robot("pepper").joint_index("LShoulderPitch")
    qdot = probe.series("qdot_d")[:, pitch]
    t = np.arange(len(qdot)) * DT
    assert qdot[np.searchsorted(t, 0.55)] < -0.4  # following the sweep before the contact
    assert abs(qdot[-1]) < 0.01  # stopped: the sweep's -0.5 rad/s no longer drives it
    assert probe.task.ref_velocity[pitch] == -0.5  # the generator's value is left as it wrote it


def release_peaks(probe: Probe, release: float) -> tuple[float, float, float]:
    """Peak |q̈_d| (rad/s²), |Δq̈_d| per step (rad/s²) and |q̇_d| (rad/s) over the arm from ``release`` s."""
    t = np.arange(len(probe.rows)) * DT
    qddot = probe.series("qddot_d")[:, arm()]
    after = t >= release - 1e-9
    jumps = np.abs(np.diff(qddot, axis=0))[after[1:]]
    return (
        float(np.max(np.abs(qddot[after]))),
        float(np.max(jumps)),
        float(np.max(np.abs(probe.series("qdot_d")[after][:, arm()]))),
    )


def test_dwell_and_blend_remove_the_release_jump() -> None:
    """Switching straight back to the reference steps q̈_d by K Δ; the dwell then the blend do not."""
    hold = [{"at": 0.0, "target": {"LShoulderPitch": 0.9, "LShoulderRoll": 0.3, "LElbowRoll": -0.5}}]
    still = {"type": "posture_sequence", "waypoints": hold}
    abrupt = run([still, {"type": "compliance", "dwell": 0.0, "blend": 0.0}], seconds=4.0)
    smooth = run([still, {"type": "compliance", "dwell": 0.3, "blend": 0.8}], seconds=4.0)
    acc_abrupt, jump_abrupt, vel_abrupt = release_peaks(abrupt, CONTACT[1])
    acc_smooth, jump_smooth, vel_smooth = release_peaks(smooth, CONTACT[1] + 0.3)
    assert acc_smooth < acc_abrupt / 3
    assert jump_smooth < jump_abrupt / 10
    assert vel_smooth < vel_abrupt
    # the dwell holds the last contact target: the reference is not tracked during it
    t = np.arange(len(smooth.rows)) * DT
    dwell = (t > CONTACT[1] + DT) & (t < CONTACT[1] + 0.3)
    tracked = smooth.series("tracked")[:, arm()]
    assert np.ptp(tracked[dwell], axis=0).max() < 1e-12
    for probe in (abrupt, smooth):  # both end on the reference
        np.testing.assert_allclose(
            probe.series("q_d")[-1][arm()], probe.series("reference")[-1][arm()], atol=0.02
        )


def test_configuration_errors_name_the_key() -> None:
    with pytest.raises(ConfigError, match=r"plugins\[1\]\.gains\.LShoulderPitc: .*LShoulderPitc"):
        run([SEQUENCE, {"type": "compliance", "gains": {"LShoulderPitc": {"K_c": 1, "K_v": 0}}}])
    with pytest.raises(ConfigError, match=r"K_c"):
        run([SEQUENCE, {"type": "compliance", "gains": {"LShoulderPitch": {"K_c": -1, "K_v": 0}}}])
    config = ControllerConfig.model_validate(
        {"robot": "pepper", "tasks": [{"type": "posture"}], "plugins": [{"type": "compliance"}]}
    )
    with pytest.raises(ConfigError, match=r"no observer publishes 'contact_observer\.joints'"):
        Controller(config, robot=robot("pepper")).run(0.1)


def test_the_log_gets_each_steps_phases_and_contacts(tmp_path: Path) -> None:
    """compliance writes its values into the log row (log_into): the columns hold, step by step, the
    phases and contact count log_values() reports, which are the plugin's own."""
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": DT,
            "tasks": [{"type": "posture", "stiffness": 20.0}],
            "constraints": [{"type": "joint_limits"}],
            "plugins": [SEQUENCE, {"type": "compliance"}],
        }
    )
    ctrl = Controller(config, robot=robot("pepper"), log_path=str(tmp_path / "log.parquet"))
    ctrl.plugins[:0] = [ScriptedResidual(ctrl, push)]
    compliance = ctrl.plugins[-1]
    seen: list[dict[str, float]] = []
    ctrl.start()
    for _ in range(150):
        ctrl.step()
        values = compliance.log_values()
        assert values == {
            **{f"phase.{j}": float(p) for j, p in zip(compliance.joints, compliance.phase, strict=True)},
            "contacts": float(compliance.contacts),
        }
        seen.append(values)
    ctrl.stop()
    table = pq.read_table(tmp_path / "log.parquet")
    assert seen[-1]["contacts"] > 0 and any(v != 0.0 for v in seen[-1].values())  # contacts happened
    for key in seen[0]:
        np.testing.assert_array_equal(table[f"compliance.{key}"].to_numpy(), [v[key] for v in seen])
