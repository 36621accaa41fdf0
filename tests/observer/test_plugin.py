"""``contact_observer`` in the real loop (controller ↔ lockstep robot process over Zenoh), and every
way a model directory can be refused at load."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
import xgboost as xgb

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.zenoh_config import free_loopback_port
from taskqp_plugins.observer import models
from taskqp_plugins.observer.features import feature_matrix
from tests.observer.pipeline import JOINTS, trained_models


def _config(plugin: dict[str, Any], interface: dict[str, Any] | None = None) -> ControllerConfig:
    return ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": 0.012,
            "interface": interface or {"type": "kinematic"},
            "tasks": [{"type": "posture", "stiffness": 20.0}],
            "constraints": [{"type": "joint_limits"}],
            "plugins": [
                {"type": "random_posture", "joints": list(JOINTS), "hold": [0.4, 0.8], "seed": 3},
                {"type": "contact_observer", **plugin},
            ],
        }
    )


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return trained_models(tmp_path_factory)


def test_observer_in_the_loop_publishes_what_the_models_say(trained: Path, tmp_path: Path) -> None:
    port = free_loopback_port()
    robot = subprocess.Popen(
        [sys.executable, "-m", "taskqp.sim.process", "pepper", "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
    )
    try:
        config = _config(
            {"models": str(trained)},
            {"type": "zenoh", "robot": "pepper", "endpoint": f"tcp/127.0.0.1:{port}"},
        )
        ctrl = Controller(config, log_path=str(tmp_path / "log.parquet"))
        ctrl.run(4.0)
    finally:
        robot.terminate()
        robot.wait(10)
    store = ctrl.datastore
    assert store.get("contact_observer.joints", tuple) == JOINTS
    assert np.all(store.get("contact_observer.delta", np.ndarray) == np.radians(2.5))
    assert store.get("contact_observer.contact", np.ndarray).dtype == bool
    log = pq.read_table(tmp_path / "log.parquet")
    card, fitted = models.load(trained)
    offset = card.latency_cycles + 1
    arm = card.arm_joints
    frame = {"episode": np.zeros(log.num_rows, int)}
    for kind in ("q_d", "qdot_d", "qddot_d", "tau_d", "q"):
        frame |= {f"{kind}.{j}": np.asarray(log[f"{kind}.{j}"]) for j in arm}
    for joint in JOINTS:
        # ε pairs command k − offset with the reading of step k, as the dataset does
        q_d, q = np.asarray(log[f"q_d.{joint}"]), np.asarray(log[f"q.{joint}"])
        eps = np.asarray(log[f"contact_observer.eps.{joint}"])
        assert np.all(eps[:offset] == 0.0)
        assert np.allclose(eps[offset:], q_d[:-offset] - q[offset:], atol=1e-12, rtol=0)
        assert np.ptp(eps) > np.radians(0.5)  # the arm really moved and lagged
        # ε_exp is the model's prediction for that command, from the same features offline
        X = feature_matrix(frame, fitted[joint].features, arm, card.dt)
        expected = fitted[joint].predict(X)
        eps_exp = np.asarray(log[f"contact_observer.eps_exp.{joint}"])
        assert np.allclose(eps_exp[offset:], expected[:-offset], atol=1e-9, rtol=0)
        r = np.asarray(log[f"contact_observer.r.{joint}"])
        assert np.allclose(r, eps - eps_exp, atol=1e-12, rtol=0)
        flag = np.asarray(log[f"contact_observer.contact.{joint}"])
        assert np.array_equal(flag == 1.0, np.abs(r) >= np.radians(2.5))
        # the model explains most of the free-motion error
        assert np.std(r[offset:]) < 0.6 * np.std(eps[offset:])


SEQUENTIAL = {"delta_deg": 0.1, "kappa": 2.0, "h_deg_s": 0.01}


def test_spread_threshold_is_the_card_s_in_the_loop(trained: Path, tmp_path: Path) -> None:
    """xgboost+history flags at max(δ, κ · spread) of the command each reading answers, and its CUSUM
    test accumulates beyond max(δ_s, κ_s · spread) of the same command; spread: false flags at δ."""
    port = free_loopback_port()
    robot = subprocess.Popen(
        [sys.executable, "-m", "taskqp.sim.process", "pepper", "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
    )
    delta = np.radians(0.3)  # small enough that the spread raises it on part of the motion
    try:
        config = _config(
            {"models": str(trained), "kind": "xgboost+history", "delta_deg": 0.3, "sequential": SEQUENTIAL},
            {"type": "zenoh", "robot": "pepper", "endpoint": f"tcp/127.0.0.1:{port}"},
        )
        ctrl = Controller(config, log_path=str(tmp_path / "log.parquet"))
        ctrl.run(3.0)
    finally:
        robot.terminate()
        robot.wait(10)
    log = pq.read_table(tmp_path / "log.parquet")
    card, fitted = models.load(trained / "xgboost+history")
    offset, arm = card.latency_cycles + 1, card.arm_joints
    frame = {"episode": np.zeros(log.num_rows, int)}
    for kind in ("q_d", "qdot_d", "qddot_d", "tau_d", "q"):
        frame |= {f"{kind}.{j}": np.asarray(log[f"{kind}.{j}"]) for j in arm}
    raised = 0  # samples where the spread raised the threshold
    by_threshold, evidence, logged = {}, {}, {}  # per joint: |r| ≥ threshold; recurrence; published
    for joint in JOINTS:
        m = fitted[joint]
        assert m.spread is not None and m.spread_k > 0
        X = feature_matrix(frame, m.features, arm, card.dt)
        spread = m.spread.predict(xgb.DMatrix(X))  # XGBoost's own predictor: the compiled path matches it
        expected = np.maximum(delta, m.spread_k * spread)
        threshold = np.asarray(log[f"contact_observer.delta.{joint}"])
        assert np.allclose(threshold[offset:], expected[:-offset], atol=1e-6, rtol=0)
        raised += int(np.sum(threshold > delta))
        r = np.asarray(log[f"contact_observer.r.{joint}"])
        theta = np.maximum(np.radians(SEQUENTIAL["delta_deg"]), SEQUENTIAL["kappa"] * spread)[:-offset]
        h, up, down = np.radians(SEQUENTIAL["h_deg_s"]), 0.0, 0.0
        evidence[joint] = np.zeros(log.num_rows)
        for k in range(offset, log.num_rows):
            up = min(max(up + (r[k] - theta[k - offset]) * card.dt, 0.0), 2 * h)
            down = min(max(down + (-r[k] - theta[k - offset]) * card.dt, 0.0), 2 * h)
            evidence[joint][k] = max(up, down) / h
        logged[joint] = np.asarray(log[f"contact_observer.evidence.{joint}"])
        assert np.allclose(logged[joint], evidence[joint], atol=1e-4, rtol=0)
        by_threshold[joint] = np.abs(r) >= threshold
    # The test is pooled (the default): past 1 in sum, every joint with evidence is flagged.
    pooled = np.sum([logged[j] for j in JOINTS], axis=0) > 1.0
    by_test = 0  # samples flagged by the test alone
    for joint in JOINTS:
        flag = np.asarray(log[f"contact_observer.contact.{joint}"])[offset:] == 1.0
        tested = (pooled & (logged[joint] > 0.0))[offset:]
        assert np.array_equal(flag, by_threshold[joint][offset:] | tested)
        by_test += int(np.sum(~by_threshold[joint][offset:] & tested))
    assert raised > 0 and by_test > 0
    fixed = Controller(
        _config({"models": str(trained), "kind": "xgboost+history", "delta_deg": 0.3, "spread": False})
    )
    fixed.run(0.5)
    assert np.all(fixed.datastore.get("contact_observer.delta", np.ndarray) == delta)


def test_raw_kind_needs_no_models_and_filters_with_a_median() -> None:
    """kind raw: ε_exp = 0, r = ε; with median_window 5 the published r is the median of the last 5."""
    ctrl = Controller(_config({"kind": "raw", "median_window": 5, "joints": list(JOINTS)}))
    ctrl.start()
    store = ctrl.datastore
    idx = [ctrl.robot.joint_index(j) for j in JOINTS]
    q_d, q, eps, res, flags = [], [], [], [], []
    for _ in range(80):
        ctrl.step()
        q_d.append(ctrl.q_d[idx].copy())
        q.append(ctrl.q_measured[idx].copy())
        eps.append(store.get("contact_observer.eps", np.ndarray).copy())
        res.append(store.get("contact_observer.residual", np.ndarray).copy())
        flags.append(store.get("contact_observer.contact", np.ndarray).copy())
    ctrl.stop()
    assert store.get("contact_observer.joints", tuple) == JOINTS
    assert np.all(store.get("contact_observer.eps_expected", np.ndarray) == 0.0)
    offset = 2  # latency 1 cycle by default + 1
    for k in range(offset + 5, 80):
        assert np.array_equal(eps[k], q_d[k - offset] - q[k])
        assert np.array_equal(res[k], np.median(eps[k - 4 : k + 1], axis=0))
        assert np.array_equal(flags[k], np.abs(res[k]) >= np.radians(2.5))
    assert np.ptp(np.array(eps)) > 0  # the posture moved: ε is not trivially zero


ARM = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")


def test_thresholds_per_joint_flag_each_joint_at_its_own() -> None:
    """delta_deg per joint: each joint is flagged against its own δ, and logs it."""
    per_joint = dict(zip(ARM, (0.05, 40.0, 40.0, 0.07), strict=True))  # deg
    ctrl = Controller(_config({"kind": "raw", "joints": list(ARM), "delta_deg": per_joint}))
    ctrl.start()
    store = ctrl.datastore
    delta = np.radians(list(per_joint.values()))
    seen = np.zeros(len(ARM), dtype=bool)
    for _ in range(120):
        ctrl.step()
        residual = store.get("contact_observer.residual", np.ndarray)
        flags = store.get("contact_observer.contact", np.ndarray)
        assert np.array_equal(flags, np.abs(residual) >= delta)
        seen |= flags
    logged = ctrl.plugins[-1].log_values()
    ctrl.stop()
    assert [logged[f"delta.{j}"] for j in ARM] == pytest.approx(delta)
    assert seen.tolist() == [True, False, False, True]  # the moved joints cross 0.05–0.07°, none 40°


@pytest.mark.parametrize("pooled", [False, True])
def test_sequential_test_flags_what_its_cusum_accumulates(pooled: bool) -> None:
    """sequential: S⁺ and S⁻ of every joint follow Page's recurrence on the published r, capped at 2h;
    a joint is flagged while |r| ≥ δ or its evidence max(S⁺, S⁻)/h exceeds 1 — pooled: while the
    evidences' sum exceeds 1 and the joint has some. With δ out of reach the moving joints are flagged
    by the test alone, the still ones never."""
    seq = {"delta_deg": 0.02, "kappa": 5.0, "h_deg_s": 0.004, "pooled": pooled}
    ctrl = Controller(_config({"kind": "raw", "joints": list(ARM), "delta_deg": 40.0, "sequential": seq}))
    ctrl.start()
    store = ctrl.datastore
    r, evidence, flags = [], [], []
    for _ in range(150):
        ctrl.step()
        r.append(store.get("contact_observer.residual", np.ndarray).copy())
        evidence.append(store.get("contact_observer.evidence", np.ndarray).copy())
        flags.append(store.get("contact_observer.contact", np.ndarray).copy())
    logged = ctrl.plugins[-1].log_values()
    ctrl.stop()
    theta, h, dt = np.radians(seq["delta_deg"]), np.radians(seq["h_deg_s"]), ctrl.dt  # no spread: θ = δ_s
    up, down = np.zeros(len(ARM)), np.zeros(len(ARM))
    for k in range(2, 150):  # r is published from the step after `offset` = 2 on
        up = np.clip(up + (r[k] - theta) * dt, 0.0, 2 * h)
        down = np.clip(down + (-r[k] - theta) * dt, 0.0, 2 * h)
        assert np.allclose(evidence[k], np.maximum(up, down) / h, rtol=0, atol=1e-9)
        by_test = (evidence[k] > 0.0) & (evidence[k].sum() > 1.0) if pooled else evidence[k] > 1.0
        assert np.array_equal(flags[k], by_test)  # |r| never reaches 40°
    assert [logged[f"evidence.{j}"] for j in ARM] == pytest.approx(evidence[-1].tolist())
    assert np.any(flags, axis=0).tolist() == [j in JOINTS for j in ARM]  # random_posture moves JOINTS
    assert np.max(evidence) == pytest.approx(2.0)  # the cap is reached and held


def test_logged_values_are_the_published_arrays_and_reach_the_log(tmp_path: Path) -> None:
    """log_values() (and the log row the plugin writes through log_into) give each joint's r, eps,
    eps_exp, contact and delta, then held_off, gaps and the CUSUM evidence, as the datastore has them
    at that step."""
    sequential = {"delta_deg": 0.02, "h_deg_s": 0.004}
    config = _config({"kind": "raw", "joints": list(ARM), "delta_deg": 0.05, "sequential": sequential})
    ctrl = Controller(
        config.model_copy(
            update={"log": config.log.model_copy(update={"path": str(tmp_path / "log.parquet")})}
        )
    )
    ctrl.start()
    store = ctrl.datastore
    expected = []
    for _ in range(80):
        ctrl.step()
        values = {}
        for name, key in (
            ("r", "residual"),
            ("eps", "eps"),
            ("eps_exp", "eps_expected"),
            ("contact", "contact"),
            ("delta", "delta"),
        ):
            array = store.get(f"contact_observer.{key}", np.ndarray)
            values.update({f"{name}.{j}": float(v) for j, v in zip(ARM, array, strict=True)})
        values["held_off"] = float(store.get("contact_observer.held_off", np.ndarray))
        values["gaps"] = float(ctrl.plugins[-1].gaps)
        evidence = store.get("contact_observer.evidence", np.ndarray)
        values.update({f"evidence.{j}": float(v) for j, v in zip(ARM, evidence, strict=True)})
        assert ctrl.plugins[-1].log_values() == values
        expected.append(values)
    ctrl.stop()
    table = pq.read_table(tmp_path / "log.parquet")
    assert any(v["contact.LShoulderPitch"] or v["contact.LElbowRoll"] for v in expected)  # flags were raised
    assert any(v["evidence.LShoulderPitch"] > 0 for v in expected)
    for key in expected[0]:
        np.testing.assert_array_equal(table[f"contact_observer.{key}"].to_numpy(), [v[key] for v in expected])


def test_thresholds_per_joint_must_name_the_monitored_joints() -> None:
    joints = list(ARM)
    message = _refused({"kind": "raw", "joints": joints, "delta_deg": {j: 2.0 for j in joints[:3]}})
    assert "delta_deg" in message and "no threshold for ['LElbowRoll']" in message
    thresholds = {**{j: 2.0 for j in joints}, "HeadYaw": 1.0}
    message = _refused({"kind": "raw", "joints": joints, "delta_deg": thresholds})
    assert "delta_deg" in message and "not monitored: ['HeadYaw']" in message


def _refused(plugin: dict[str, Any]) -> str:
    with pytest.raises(ConfigError) as err:
        Controller(_config(plugin))
    message = str(err.value)
    assert "\n" not in message
    return message


def test_models_whose_features_do_not_match_the_configuration_are_refused(trained: Path) -> None:
    card, fitted = models.load(trained)
    wrong = [*fitted[JOINTS[0]].features[:-1], "LWristYaw.tau_d_lag8"]
    message = _refused({"models": str(trained), "features": {JOINTS[0]: wrong}})
    assert str(trained / models.CARD) in message and JOINTS[0] in message and "features" in message
    assert "linear+xgboost" in _refused(
        {"models": str(trained), "kind": "linear+xgboost", "joints": ["HeadYaw"]}
    )
    assert "latency" in _refused({"models": str(trained), "latency_cycles": card.latency_cycles + 1})
    assert "models" in _refused({"kind": "xgboost"})


def test_corrupted_or_truncated_model_files_are_refused(trained: Path, tmp_path: Path) -> None:
    broken = tmp_path / "models"
    shutil.copytree(trained, broken)
    path = broken / f"{JOINTS[0]}.ubj"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    message = _refused({"models": str(broken)})
    assert str(path) in message and "sha256" in message
    # without the hash, XGBoost's own reader refuses it, as one line naming the file
    card = json.loads((broken / models.CARD).read_text())
    del card["models"][JOINTS[0]]["sha256"]
    (broken / models.CARD).write_text(json.dumps(card))
    message = _refused({"models": str(broken)})
    assert str(path) in message and "not a readable XGBoost model" in message
    (broken / models.CARD).write_text("{")
    assert "not JSON" in _refused({"models": str(broken)})
