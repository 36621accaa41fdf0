"""``taskqp observer collect`` end to end: real robot processes over Zenoh, two workers under their own
key prefixes, shards read as one; contact rows dropped and counted from the truth; coverage."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from taskqp import protocol
from taskqp.robot.model import load_robot
from taskqp.sim.config import SimConfig
from taskqp_plugins.observer.collect import ARM_JOINTS
from taskqp_plugins.observer.coverage import coverage_report, joint_coverage
from taskqp_plugins.observer.dataset import columns, read_dataset
from taskqp_plugins.observer.scenarios import PushPlan

ROOT = Path(__file__).resolve().parents[2]


def collect(out: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "taskqp.cli", "observer", "collect", "--out", str(out), "--no-progress"]
    return subprocess.run([*command, *args], capture_output=True, text=True, timeout=600, check=check)


@pytest.fixture(scope="module")
def two_workers(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("two") / "data"
    collect(out, "--duration", "120", "--workers", "2", "--shard-seconds", "20", "--seed", "3")
    return out


def test_two_workers_write_one_dataset(two_workers: Path) -> None:
    table, manifest = read_dataset(two_workers)
    dt = SimConfig.load(ROOT / "etc/sim/pepper.yaml").control_dt
    assert table.num_rows == round(120 / dt) == sum(s["rows"] for s in manifest["shards"])
    assert {s["worker"] for s in manifest["shards"]} == {0, 1}
    assert len({s["seed"] for s in manifest["shards"]}) == 2
    assert table.column_names == columns(ARM_JOINTS)
    assert manifest["latency_cycles"] == SimConfig.load(ROOT / "etc/sim/pepper.yaml").latency_cycles
    assert manifest["measurement_offset"] == manifest["latency_cycles"] + 1
    # each worker's robot process served its own prefix (its log says so), in lockstep
    for w in (0, 1):
        log = (two_workers / "logs" / f"robot-w{w}.log").read_text()
        assert f"on {protocol.Keys(f'pepper-w{w}').prefix}/**" in log
    # episodes are contiguous runs of cycles, and the workers' episodes differ
    episode, k = np.asarray(table["episode"]), np.asarray(table["k"])
    same = episode[1:] == episode[:-1]
    assert np.all(k[1:][same] == k[:-1][same] + 1)
    assert len(set(episode[k == k.min()].tolist())) == 2
    # what was sent moved the arm: q_d spans a good part of each monitored joint's range
    for j in manifest["joints"]:
        assert np.ptp(np.asarray(table[f"q_d.{j}"])) > 0.3
    # free motion: no contact kept, no external torque; the reading is the true angle ± encoder error
    assert not np.any(table["contact"]) and not np.any(table["self_contact"])
    sim = SimConfig.load(ROOT / "etc/sim/pepper.yaml")
    for j in ARM_JOINTS:
        assert np.all(np.asarray(table[f"tau_ext.{j}"]) == 0.0)
        error = np.abs(np.asarray(table[f"q.{j}"]) - np.asarray(table[f"q_true.{j}"]))
        assert error.max() < 6 * sim.encoder.noise_std + sim.encoder.resolution
    stats = manifest["collection"]
    assert stats["rows"] == table.num_rows and stats["cycles"] >= table.num_rows
    assert set(manifest["coverage"]) == set(manifest["joints"])


def test_saturation_flag_matches_the_true_torque(two_workers: Path) -> None:
    table, _ = read_dataset(two_workers)
    robot = load_robot("pepper")
    for j in ARM_JOINTS:
        effort = robot.limits.effort[robot.joint_index(j)]  # stiffness 1 in etc/sim/pepper.yaml
        tau = np.abs(np.asarray(table[f"tau_act.{j}"]))
        flag = np.asarray(table[f"saturated.{j}"])
        assert np.all(tau[~flag] < effort)  # the flag is an OR over the answer's window: never missing
        assert np.all(tau <= effort * (1 + 1e-9))


def test_contact_rows_are_dropped_and_counted(tmp_path: Path) -> None:
    """Without the clearance and the self-collision constraint the arm hits the body (truth)."""
    config = yaml.safe_load((ROOT / "etc/pepper_random_free_motion.yaml").read_text())
    config["constraints"] = [{"type": "joint_limits"}]
    plugin = config["plugins"][0]
    plugin.pop("clearance")
    plugin.update(margin=0.0, hold=[0.1, 0.3])
    path = tmp_path / "touchy.yaml"
    path.write_text(yaml.safe_dump(config))
    out = tmp_path / "data"
    collect(out, "--duration", "30", "--config", str(path))
    table, manifest = read_dataset(out)
    stats = manifest["collection"]
    dropped = manifest["dropped_contact"]
    assert dropped > 0 and dropped == stats["dropped_contact"]
    assert dropped == sum(s["dropped_contact"] for s in manifest["shards"])
    assert not np.any(table["contact"]) and not np.any(table["self_contact"])
    # every cycle run is a kept row, a dropped one, or one answered after the end
    offset = manifest["measurement_offset"]
    assert stats["cycles"] - offset == table.num_rows + dropped + stats["dropped_no_truth"]
    k = np.asarray(table["k"])
    assert (k.max() - k.min() + 1) - table.num_rows == dropped + stats["dropped_no_truth"]
    # rows around a gap are in different episodes
    episode = np.asarray(table["episode"])
    gaps = np.flatnonzero(np.diff(k) != 1)
    assert np.all(episode[gaps] != episode[gaps + 1])


def test_shipped_config_covers_the_range_without_ratchet(two_workers: Path) -> None:
    _, manifest = read_dataset(two_workers)
    for j, figures in manifest["coverage"].items():
        assert not figures["ratchets"], (j, figures)
        assert figures["covered"] >= 0.5, (j, figures)
    json.dumps(manifest["coverage"])  # stays plain JSON


def test_coverage_detects_a_ratchet() -> None:
    """A joint that can only increase (the old 5 cm margin on LShoulderRoll) is flagged."""
    rng = np.random.default_rng(0)
    steps = np.abs(rng.normal(0, 0.002, 5000))
    ratchet = np.minimum(np.cumsum(steps), 1.5)
    assert joint_coverage(ratchet, 0.0, 1.56, 0.012)["ratchets"]
    free = 0.78 + 0.77 * np.sin(np.linspace(0, 40, 5000))
    figures = coverage_report({"q_d.J": free}, ["J"], {"J": (0.0, 1.56)}, 0.012)["J"]
    assert not figures["ratchets"] and figures["covered"] >= 0.95


def test_bad_arguments_exit_2_with_one_line(tmp_path: Path) -> None:
    result = collect(tmp_path / "d", "--joints", "RShoulderPitch", check=False)
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "RShoulderPitch" in result.stderr
    assert not (tmp_path / "d").exists()


def test_external_joint_torque_matches_mujoco() -> None:
    """Jᵀf from the truth's wrenches equals MuJoCo's own generalized force of the applied wrench."""
    import mujoco

    from taskqp.robot.module import load_robot_module
    from taskqp.sim.robot import SimRobot
    from taskqp_plugins.observer.collect import external_joint_torque

    model = load_robot("pepper")
    sim = SimRobot(load_robot_module("pepper"), SimConfig.load(ROOT / "etc/sim/pepper.yaml"))
    q0 = sim.default_q.copy()
    q0[model.joint_index("LShoulderRoll")], q0[model.joint_index("LElbowRoll")] = 0.5, -0.8
    sim.reset(q0)
    sm = sim.sim_model
    com = {link: sm.model.body_ipos[body].copy() for link, body in sm.link_bodies.items()}
    arm = [model.joint_index(j) for j in ARM_JOINTS]
    checked = 0
    for link, point in PushPlan().sites:  # hand, forearm, upper arm
        for force in ((0.0, 0.0, -10.0), (0.0, 10.0, 3.0), (7.0, -2.0, 0.0)):
            sim.apply_touch(link, np.array(point), np.array(force), duration=0.05, ramp=0.0)
            sim.step(q0)
            truth = sim.truth()
            mine = external_joint_torque(model.model, model.model.createData(), truth.q, truth.external, com)
            data = mujoco.MjData(sm.model)  # kinematics at the state the truth reports
            data.qpos[:] = sim.mj_data.qpos
            mujoco.mj_forward(sm.model, data)
            body, wrench = sm.link_bodies[link], truth.external[link]
            qfrc = np.zeros(sm.model.nv)
            mujoco.mj_applyFT(sm.model, data, wrench[:3], wrench[3:], data.xipos[body], body, qfrc)
            reference = qfrc[sm.motor_dof]  # = the gap dof's: both turn the link about the joint axis
            np.testing.assert_allclose(mine[arm], reference[arm], rtol=1e-9, atol=1e-12)
            assert np.abs(reference[arm]).max() > 0.1
            checked += 1
            for _ in range(10):
                sim.step(q0)
    assert checked == 9


def test_touch_scenario_keeps_and_labels_pushes(tmp_path: Path) -> None:
    out = tmp_path / "touch"
    collect(out, "--scenario", "touch", "--duration", "30")
    table, manifest = read_dataset(out)
    pushes = manifest["pushes"]
    assert len(pushes) >= 3 and manifest["dropped_contact"] == 0
    push_id, link = np.asarray(table["push_id"]), np.asarray(table["push_link"])
    force = np.asarray(table["push_force"])
    tau_ext = np.column_stack([np.asarray(table[f"tau_ext.{j}"]) for j in ARM_JOINTS])
    pushed = push_id >= 0
    assert np.all(np.asarray(table["contact"])[pushed])  # a push is a (non-self) contact, kept
    assert np.all(tau_ext[~pushed & ~np.asarray(table["contact"])] == 0.0)
    seen = 0
    for push in pushes:
        rows = pushed & (push_id == push["push_id"])
        if not rows.any():
            continue  # sent at the very end
        seen += 1
        assert set(link[rows]) == {push["link"]}
        assert force[rows].max() == pytest.approx(push["level"], rel=1e-9)  # full force reached
        # as long as the push lasts, within a cycle (the robot applies it at its next cycle)
        assert abs(rows.sum() * manifest["dt"] - push["duration"]) <= 2 * manifest["dt"]
        assert np.abs(tau_ext[rows]).max() > 0.01
    assert seen >= 3
