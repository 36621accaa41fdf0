"""Scripted touches, the scene's obstacles and the video recorder."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from taskqp.errors import ConfigError
from taskqp.robot.module import load_robot_module
from taskqp.sim.config import Obstacle, SimConfig
from taskqp.sim.robot import SimRobot
from taskqp.sim.scenario import Scenario, Touch

ROOT = Path(__file__).resolve().parents[2]
CONFIG = SimConfig.load(ROOT / "etc" / "sim" / "pepper.yaml")
PUSH = ROOT / "etc" / "scenarios" / "push_left_forearm.yaml"


def hold_until(robot: SimRobot, t: float) -> None:
    while robot.time < t - 1e-9:
        robot.step(robot.default_q)


def test_shipped_scenario_pushes_the_left_forearm_outwards() -> None:
    scenario = Scenario.load(PUSH)
    (touch,) = scenario.touches
    robot = SimRobot(load_robot_module("pepper"), CONFIG, scenario=scenario)
    roll = robot.joint_names.index("LShoulderRoll")
    hold_until(robot, touch.onset - 0.1)
    assert robot.truth().external == {}
    before = robot.truth().q[roll]
    hold_until(robot, touch.end - 0.1)
    pushed = robot.truth()
    np.testing.assert_allclose(pushed.external["LForeArm"][:3], touch.force)
    assert np.degrees(pushed.q[roll] - before) > 3.0  # outwards: the roll opens
    hold_until(robot, touch.end + 1.0)
    assert robot.truth().external == {}
    assert abs(np.degrees(robot.truth().q[roll] - before)) < 1.5  # back, up to backlash and friction


def test_scenario_times_restart_at_reset() -> None:
    scenario = Scenario(
        touches=[Touch(link="l_wrist", point=(0, 0, 0), force=(0, 0, 5), onset=0.1, duration=0.2)]
    )
    robot = SimRobot(load_robot_module("pepper"), CONFIG, scenario=scenario)
    for _ in range(2):
        hold_until(robot, 0.2)
        assert "l_wrist" in robot.truth().external
        robot.reset()


def test_ramp_profile() -> None:
    touch = Touch(link="x", point=(0, 0, 0), force=(1, 0, 0), onset=1.0, duration=1.0, ramp=0.1)
    times = [0.99, 1.0, 1.05, 1.1, 1.5, 1.95, 2.0]
    assert [touch.scale(t) for t in times] == pytest.approx([0, 0, 0.5, 1, 1, 0.5, 0])
    step = touch.model_copy(update={"ramp": 0.0})
    assert [step.scale(t) for t in (0.99, 1.0, 1.99, 2.0)] == [0, 1, 1, 0]


def test_force_at_a_point_equals_its_wrench_at_the_com() -> None:
    robot = SimRobot(load_robot_module("pepper"), CONFIG)
    m, d = robot.mj_model, robot.mj_data
    body = robot.sim_model.link_bodies["LForeArm"]
    touch = Touch(link="LForeArm", point=(0.07, 0.02, -0.01), force=(3, -4, 5), onset=0, duration=1, ramp=0)
    wrench = touch.wrench(m, d, body, 0.5)
    point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ np.array(touch.point)
    direct, via_com = np.zeros(m.nv), np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, np.array(touch.force, float), np.zeros(3), point, body, direct)
    mujoco.mj_applyFT(m, d, wrench[:3], wrench[3:], d.xipos[body].copy(), body, via_com)
    np.testing.assert_allclose(via_com, direct, atol=1e-12)


def test_obstacle_contact_is_reported_on_the_link() -> None:
    # A wall in front of the left hand; the arm is commanded forward through it.
    wall = Obstacle(name="wall", shape="box", pos=(0.33, 0.17, 0.7), size=(0.02, 0.2, 0.3))
    robot = SimRobot(load_robot_module("pepper"), CONFIG.model_copy(update={"obstacles": [wall]}))
    q = robot.default_q.copy()
    for name, value in {"LShoulderPitch": 0.6, "LElbowYaw": 0.0, "LElbowRoll": -0.05}.items():
        q[robot.joint_names.index(name)] = value
    for _ in range(150):
        robot.step(q)
    contacts = robot.truth().contacts
    assert contacts, "the hand should press on the wall"
    total = sum(contacts.values())
    assert total[0] < -1.0  # the wall pushes the arm back (−x)
    assert set(contacts) <= {"l_wrist", "l_gripper", "LForeArm", "LElbow"}


GOOD_TOUCH = "link: l_wrist, point: [0, 0, 0], force: [1, 0, 0], onset: 0"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "touches: [{link: l_wrist, force: [1, 0, 0], onset: 0, duration: 1}]",
            "touches[0].point: Field required",
        ),
        ("touchez: []", "touchez: unknown key"),
        (
            f"touches: [{{{GOOD_TOUCH}, duration: 1, ramp: 0.6}}]",
            "touches[0]: Value error, ramp in plus ramp out",
        ),
        (f"touches: [{{{GOOD_TOUCH}, duration: 0}}]", "touches[0].duration: Input should be greater than 0"),
        ("touches: [", "line 2: invalid YAML"),
    ],
)
def test_bad_scenarios_are_config_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "scenario.yaml"
    path.write_text(text + "\n")
    with pytest.raises(ConfigError) as info:
        Scenario.load(path)
    assert str(info.value).startswith(f"{path}: {message}")


def test_unknown_link_is_a_config_error(tmp_path: Path) -> None:
    path = tmp_path / "scenario.yaml"
    path.write_text(
        "touches: [{link: LForearm, point: [0, 0, 0], force: [1, 0, 0], onset: 0, duration: 1}]\n"
    )
    with pytest.raises(ConfigError, match=r"scenario.yaml: touches\[0\]\.link: unknown link 'LForearm'"):
        SimRobot(load_robot_module("pepper"), CONFIG, scenario=Scenario.load(path))


def test_recorder_writes_mp4(tmp_path: Path) -> None:
    """Offscreen rendering works here (EGL, tests/conftest.py); where it does not, the robot process
    says so and runs on (tests/sim/test_zenoh_e2e.py)."""
    from taskqp.sim.video import Recorder

    robot = SimRobot(load_robot_module("pepper"), CONFIG, scenario=Scenario.load(PUSH))
    recorder = Recorder(robot.mj_model, robot.mj_data, tmp_path / "push.mp4", every=2, width=160, height=120)
    with recorder:
        for _ in range(6):
            robot.step(robot.default_q)
            recorder.capture()
    assert recorder.frames == 3
    assert (tmp_path / "push.mp4").stat().st_size > 1000


def test_obstacles_are_placed_as_configured() -> None:
    back = Obstacle(
        name="back", shape="capsule", pos=(0.5, 0.0, 0.9), rpy=(0.0, np.pi / 2, 0.0), size=(0.1, 0.2)
    )
    robot = SimRobot(load_robot_module("pepper"), CONFIG.model_copy(update={"obstacles": [back]}))
    geom = robot.mj_model.geom("back")
    np.testing.assert_allclose(robot.mj_data.geom_xpos[geom.id], back.pos)
    axis = robot.mj_data.geom_xmat[geom.id].reshape(3, 3)[:, 2]  # a capsule's length runs along its z
    np.testing.assert_allclose(np.abs(axis), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(geom.size[:2], back.size)


def test_person_back_scenario_blocks_the_opening_arm() -> None:
    """etc/scenarios/person_back.yaml puts a back within reach: the left hand meets it and stops."""
    scenario = Scenario.load(ROOT / "etc" / "scenarios" / "person_back.yaml")
    robot = SimRobot(load_robot_module("pepper"), CONFIG, scenario=scenario)
    assert [o.name for o in robot.config.obstacles] == ["person_back"]
    q = robot.default_q.copy()
    joint = robot.joint_names.index
    q[joint("LShoulderPitch")], q[joint("LElbowYaw")], q[joint("LElbowRoll")] = 0.8, -1.5, -0.1
    for k in range(400):
        q[joint("LShoulderRoll")] = min(0.1 + 0.004 * k, 1.5)  # rad: opening the arm, 0.33 rad/s
        robot.step(q)
    contacts = robot.truth().contacts
    assert set(contacts) & {"l_wrist", "l_gripper", "LForeArm"}, contacts
    assert np.linalg.norm(sum(contacts.values())) > 1.0  # N: the back pushes the hand back
    assert robot.encoders()[joint("LShoulderRoll")] < 1.0  # blocked, though commanded to 1.5 rad


def test_a_pressing_hand_lets_go_at_its_end_even_when_the_arm_came_back_at_it() -> None:
    """A pressing hand (stiffness) pushes the forearm outwards while the shoulder is commanded inwards,
    into the hand: at the push's end the arm is past the hand's anchor. The hand must let go then; the
    last touch of a scenario used to leave its last force applied to the end of the run."""
    touch = Touch(
        link="LForeArm",
        point=(0.06, 0, 0),
        force=(0, 10, 0),
        onset=0.2,
        duration=0.6,
        ramp=0.05,
        stiffness=400,
    )
    robot = SimRobot(load_robot_module("pepper"), CONFIG, scenario=Scenario(touches=[touch]))
    roll = robot.joint_names.index("LShoulderRoll")
    q = robot.default_q.copy()
    q[roll] = 0.6
    while robot.time < touch.onset:
        robot.step(q)
    q[roll] = 0.25  # inwards (−y at the forearm), against the push
    while robot.time < touch.end - 0.05:
        robot.step(q)
        assert robot.truth().external  # pressing all along
    while robot.time < touch.end + robot.control_dt:
        robot.step(q)
    for _ in range(round(1.0 / robot.control_dt)):
        robot.step(q)
        assert robot.truth().external == {}, f"still pushed at {robot.time:.3f} s"
    assert not robot.mj_data.xfrc_applied.any()
