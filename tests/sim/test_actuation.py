"""The simulated Pepper behaves like the calibrated actuator model, measured by running the simulator.

Calibration targets (observer-feasibility.md): (a) free-motion tracking error above 2.5° in at least 5%
of the shoulder samples, (b) gravity sag of the horizontal arm under 5°, (c) a 10 N push across the
forearm at the hand deflecting the shoulder by at least 5°.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from taskqp.robot.module import load_robot_module
from taskqp.sim.config import SimConfig
from taskqp.sim.robot import SimRobot

ROOT = Path(__file__).resolve().parents[2]
CONFIG = SimConfig.load(ROOT / "etc" / "sim" / "pepper.yaml")
LEFT_ARM = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw"]
SHOULDERS = ["LShoulderPitch", "LShoulderRoll"]
# Set-point box for the free motion (rad), in LEFT_ARM order: the arm stays out of its body.
SETPOINT_BOX = np.array([[-1.5, 1.5], [0.1, 1.2], [-1.8, 1.8], [-1.4, -0.1], [-1.6, 1.6]])


def make_robot(seed: int = 0, **changes: object) -> SimRobot:
    config = CONFIG.model_copy(update=changes) if changes else CONFIG
    return SimRobot(load_robot_module("pepper"), config, seed=seed)


@pytest.fixture(scope="module")
def robot() -> SimRobot:
    return make_robot()


def index(robot: SimRobot, names: list[str]) -> list[int]:
    return [robot.joint_names.index(n) for n in names]


def random_setpoint_motion(robot: SimRobot, seconds: float, vmax: float, seed: int) -> np.ndarray:
    """Commands per cycle: the left arm moves between random set-points along quintic segments whose
    peak velocity is drawn in [1, vmax] rad/s, with random pauses; the rest holds the default posture."""
    rng = np.random.default_rng(seed)
    arm = index(robot, LEFT_ARM)
    dt = robot.control_dt
    commands = np.tile(robot.encoders(), (round(seconds / dt), 1))
    current = commands[0, arm].copy()
    c = 0
    while c < len(commands):
        goal = rng.uniform(SETPOINT_BOX[:, 0], SETPOINT_BOX[:, 1])
        duration = max(1.875 * np.abs(goal - current).max() / rng.uniform(1.0, vmax), 0.2)  # s
        s = np.arange(1, int(np.ceil(duration / dt)) + 1) / np.ceil(duration / dt)
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5  # quintic: peak rate 1.875 / duration
        segment = current + np.outer(blend, goal - current)
        segment = np.vstack([segment, np.tile(goal, (int(rng.uniform(0.0, 0.4) / dt), 1))])
        n = min(len(segment), len(commands) - c)
        commands[c : c + n, arm] = segment[:n]
        c += n
        current = goal
    return commands


def hold(robot: SimRobot, q: np.ndarray, seconds: float) -> None:
    for _ in range(round(seconds / robot.control_dt)):
        robot.step(q)


def arm_pose(robot: SimRobot, **angles: float) -> np.ndarray:
    """The default posture with the left arm at 0 (horizontal, forward) except ``angles``."""
    q = robot.default_q.copy()
    for name in LEFT_ARM:
        q[robot.joint_names.index(name)] = angles.get(name, 0.0)
    return np.clip(q, robot.sim_model.lower, robot.sim_model.upper)


# --- calibration -------------------------------------------------------------------------------------


def test_a_free_motion_error_exceeds_threshold_on_shoulders(robot: SimRobot) -> None:
    commands = random_setpoint_motion(robot, seconds=20.0, vmax=3.0, seed=0)
    rates = np.abs(np.diff(commands, axis=0)).max() / robot.control_dt
    assert 2.0 < rates <= 3.05  # the motion is as fast as the calibration asks, no faster
    robot.reset(commands[0])
    errors = []
    for q_d in commands:
        robot.step(q_d)
        errors.append(q_d - robot.encoders())
    err = np.degrees(np.abs(np.array(errors)[:, index(robot, SHOULDERS)]))
    fraction = (err > 2.5).mean(axis=0)
    assert np.all(fraction >= 0.05), f"fraction of samples over 2.5°: {fraction}"


def test_b_gravity_sag_of_horizontal_arm_is_small(robot: SimRobot) -> None:
    q = arm_pose(robot)
    robot.reset(q)
    hold(robot, q, 1.0)
    sag = np.degrees(np.abs(q - robot.encoders())[index(robot, SHOULDERS)])
    assert np.all(sag < 5.0), f"sag {sag}°"
    assert sag[0] > 1.0  # the pitch does sag: the PD has a finite gain


def test_c_push_across_forearm_deflects_shoulder(robot: SimRobot) -> None:
    q = arm_pose(robot, LShoulderRoll=0.15)  # off the roll stop
    robot.reset(q)
    hold(robot, q, 0.5)
    before = robot.encoders()
    # 10 N upwards at the hand, perpendicular to the horizontal forearm (the feasibility push).
    robot.apply_touch("l_wrist", np.array([0.05, 0.0, 0.0]), np.array([0.0, 0.0, 10.0]), duration=2.0)
    hold(robot, q, 1.0)
    deflection = np.degrees(robot.encoders() - before)[index(robot, SHOULDERS)]
    assert deflection[0] <= -5.0, f"shoulder deflection {deflection}° (pitch must turn the arm up)"


# --- behaviour ---------------------------------------------------------------------------------------


def encoder_run(robot: SimRobot, commands: np.ndarray) -> np.ndarray:
    robot.reset()
    out = []
    for q in commands:
        robot.step(q)
        out.append(robot.encoders())
    return np.array(out)


def test_same_seed_same_encoders_and_other_seed_other_noise() -> None:
    a, b, c = make_robot(seed=3), make_robot(seed=3), make_robot(seed=4)
    commands = random_setpoint_motion(a, seconds=1.0, vmax=3.0, seed=1)
    run_a, run_b, run_c = encoder_run(a, commands), encoder_run(b, commands), encoder_run(c, commands)
    np.testing.assert_array_equal(run_a, run_b)
    assert np.mean(run_a != run_c) > 0.1  # 0.3 mrad of noise flips a 1.5 mrad count about 20% of the time
    np.testing.assert_allclose(run_a, run_c, atol=np.radians(0.5))


def test_advancing_before_the_answer_gives_the_same_run() -> None:
    """The robot process simulates cycle k before the answer to state k arrives (latency ≥ 1):
    the encoders must be those of command-then-step, cycle for cycle."""
    serial, overlapped = make_robot(seed=5), make_robot(seed=5)
    rng = np.random.default_rng(0)
    overlapped.advance()  # cycle 0 runs on the held reference
    for k in range(60):
        q = serial.default_q + rng.uniform(-0.3, 0.3, len(serial.joint_names))
        serial.step(q)
        overlapped.command(q, answers=k)
        assert np.array_equal(serial.encoders(), overlapped.encoders()), k  # state k+1
        overlapped.advance()  # cycle k+1, computed before the answer to state k+1


def test_command_takes_effect_one_cycle_later(robot: SimRobot) -> None:
    robot.reset()
    q = robot.encoders()
    hold(robot, q, 0.3)
    j = robot.joint_names.index("LElbowYaw")
    motor_before = robot.truth().motor_q[j]
    stepped = q.copy()
    stepped[j] += 0.3
    robot.step(stepped)  # sent at cycle c: cycle c still tracks the previous command
    assert abs(robot.truth().motor_q[j] - motor_before) < 1e-4
    robot.step(stepped)  # used during c + 1
    assert robot.truth().motor_q[j] - motor_before > 0.02


def test_without_latency_the_command_acts_in_its_cycle() -> None:
    robot = make_robot(latency_cycles=0)
    q = robot.encoders()
    hold(robot, q, 0.3)
    j = robot.joint_names.index("LElbowYaw")
    motor_before = robot.truth().motor_q[j]
    q[j] += 0.3
    robot.step(q)
    assert robot.truth().motor_q[j] - motor_before > 0.02


def test_commands_are_clamped_to_joint_limits(robot: SimRobot) -> None:
    robot.reset()
    j = robot.joint_names.index("LShoulderRoll")
    q = robot.encoders()
    q[j] = 3.0  # far past the 1.562 rad limit
    hold(robot, q, 1.0)
    act = robot.mj_data.act[robot.sim_model.actuator_act[j]]
    assert act == pytest.approx(robot.sim_model.upper[j], abs=1e-12)  # the reference stops at the limit
    assert robot.truth().q[j] < robot.sim_model.upper[j] + CONFIG.constraints.stop_margin
    q[j] = -3.0
    hold(robot, q, 1.0)
    assert robot.mj_data.act[robot.sim_model.actuator_act[j]] == pytest.approx(robot.sim_model.lower[j])


def test_encoders_are_quantized() -> None:
    robot = make_robot(encoder=CONFIG.encoder.model_copy(update={"noise_std": 0.0}))
    commands = random_setpoint_motion(robot, seconds=0.5, vmax=3.0, seed=2)
    counts = encoder_run(robot, commands) / (2 * np.pi / 4096)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert len(np.unique(counts[:, robot.joint_names.index("LShoulderPitch")])) > 10


def test_encoder_noise_has_the_configured_size(robot: SimRobot) -> None:
    robot.reset()
    truth, readings = [], []
    for _ in range(300):
        robot.step(robot.default_q)
        truth.append(robot.truth().q)
        readings.append(robot.encoders())
    error = np.array(readings) - np.array(truth)
    # Noise of 0.3 mrad plus uniform quantization of 1.53 mrad / sqrt(12) = 0.44 mrad.
    assert 0.4e-3 < error.std() < 0.65e-3
    assert np.abs(error).max() < 0.3e-3 * 5 + np.pi / 4096


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_touch_deflects_the_joint_in_the_force_direction(robot: SimRobot, sign: float) -> None:
    q = arm_pose(robot, LShoulderRoll=0.3, LElbowRoll=-0.6)
    robot.reset(q)
    hold(robot, q, 0.5)
    before = robot.truth().q
    link, point = "LForeArm", np.array([0.08, 0.0, 0.0])
    force = sign * np.array([0.0, 6.0, 0.0])
    # Expected direction: the generalized force of the push on each joint, Jᵀ f.
    m, d = robot.mj_model, robot.mj_data
    body = robot.sim_model.link_bodies[link]
    jac = np.zeros((3, m.nv))
    world_point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ point
    mujoco.mj_jac(m, d, jac, None, world_point, body)
    expected = (jac.T @ force)[robot.sim_model.motor_dof]
    robot.apply_touch(link, point, force, duration=1.0)
    hold(robot, q, 0.6)
    moved = robot.truth().q - before
    j = robot.joint_names.index("LElbowRoll")
    assert np.sign(moved[j]) == np.sign(expected[j]) and abs(moved[j]) > np.radians(1.0)
    assert "LForeArm" in robot.truth().external
    hold(robot, q, 0.6)  # the touch has ended
    assert robot.truth().external == {}
