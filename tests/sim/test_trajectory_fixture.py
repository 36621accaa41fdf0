"""The simulator answers a fixed command sequence with the same measured angles as when the shipped
observer models' data were recorded (their features are these trajectories): a guard for speed work
on the simulator. The reference, ``tests/data/sim_trajectory_pepper.npz``, was recorded with the
simulator before it was optimised (``python -m tests.sim.test_trajectory_fixture`` rewrites it; only
do so for a change that is meant to move the trajectories, and retrain the shipped models then).

The sequence sweeps every joint, drives the left forearm against the torso (self-contacts) and pushes
it with a touch, so actuation, backlash, friction, contacts, external forces and the encoder model
(noise and quantization) are all on the path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from taskqp.robot.module import load_robot_module
from taskqp.sim.config import SimConfig
from taskqp.sim.robot import SimRobot

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = ROOT / "tests" / "data" / "sim_trajectory_pepper.npz"
CYCLES = 250  # 3 s at 12 ms
SEED = 3
TOUCH_CYCLE = 120


def run() -> dict[str, np.ndarray]:
    """Encoder readings (rad), true link angles (rad) and per-cycle contact counts for the sequence."""
    robot = SimRobot(
        load_robot_module("pepper"), SimConfig.load(ROOT / "etc" / "sim" / "pepper.yaml"), seed=SEED
    )
    names = robot.joint_names
    lower, upper, start = robot.sim_model.lower, robot.sim_model.upper, robot.default_q
    phase = np.arange(len(names))
    # Against the body: shoulder forward, arm adducted, elbow bent across the torso (rad).
    inward = dict(LShoulderPitch=0.4, LShoulderRoll=0.01, LElbowYaw=-1.6, LElbowRoll=-1.5)
    encoders, truth, contacts = [], [], []
    for k in range(CYCLES):
        t = k * robot.control_dt
        q = start + 0.15 * (upper - lower) * np.sin(2.0 * t + phase)
        if k >= 60:
            blend = min((k - 60) / 40, 1.0)
            for name, value in inward.items():
                i = names.index(name)
                q[i] = (1 - blend) * q[i] + blend * value
        if k == TOUCH_CYCLE:
            robot.apply_touch("LForeArm", np.zeros(3), np.array([0.0, 12.0, 0.0]), duration=0.4)
        robot.step(np.clip(q, lower, upper))
        encoders.append(robot.encoders())
        state = robot.truth()
        truth.append(state.q)
        contacts.append(robot.mj_data.ncon)
    return {"encoders": np.array(encoders), "truth_q": np.array(truth), "contacts": np.array(contacts)}


def test_the_command_sequence_gives_the_recorded_angles() -> None:
    reference = np.load(FIXTURE)
    got = run()
    assert reference["contacts"].max() > 0 and got["contacts"].max() > 0  # contacts are on the path
    np.testing.assert_array_equal(got["contacts"], reference["contacts"])
    np.testing.assert_allclose(got["truth_q"], reference["truth_q"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got["encoders"], reference["encoders"])


if __name__ == "__main__":
    np.savez_compressed(FIXTURE, **run())
    print(f"wrote {FIXTURE}")
