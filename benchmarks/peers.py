"""taskqp against pink and the raw pinocchio floor, on the same problems, in one run.

The problem (as in ../shared/reference/anchors.md): a posture task (weight 1e-3) plus a full 6-D
hand task following a moving target, with joint limits; P1 = panda (7 joints), P2 = talos (32
joints, fixed pelvis); dt = 5 ms; 5000 steps. taskqp solves it at the acceleration level (transform
task, joint_limits with position/velocity/acceleration bounds); pink at the velocity level
(FrameTask + PostureTask, configuration and velocity limits). Both with DAQP, taskqp also with its
default persistent proxsuite. Figures are µs per step (median / p99) and the ratio of medians to the
floor (forward kinematics + joint Jacobians + frame placements + one frame Jacobian).

    pip install -e '.[robots,bench]'
    python benchmarks/peers.py [--steps 5000]

TSID is not included: its 1.10 wheel does not build here and 1.7.1 needs pinocchio 3.4 in a separate
environment (anchors.md), which cannot share a process with taskqp's pinocchio 4.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.robot.model import RobotModel, load_robot

HANDS = {"panda": "panda_hand", "talos": "gripper_left_base_link"}
DT = 0.005  # s


RADIUS, RATE = 0.05, 2.0  # m, rad/s: the target circles at 0.1 m/s


def target_at(start: pin.SE3, k: int) -> pin.SE3:
    """The hand target at step k: a 5 cm circle in the world y-z plane around the start pose."""
    target = start.copy()
    phase = k * DT * RATE
    target.translation = start.translation + RADIUS * np.array([0.0, np.cos(phase) - 1.0, np.sin(phase)])
    return target


def target_motion(k: int) -> tuple[np.ndarray, np.ndarray]:
    """World velocity (m/s) and acceleration (m/s²) of the target at step k: the feed-forward."""
    phase = k * DT * RATE
    velocity = RADIUS * RATE * np.array([0.0, -np.sin(phase), np.cos(phase)])
    return velocity, -(RATE**2) * RADIUS * np.array([0.0, np.cos(phase), np.sin(phase)])


def timed(steps: int, step: Callable[[int], None], error: Callable[[int], float]) -> tuple[np.ndarray, float]:
    """Per-step µs of ``step``, and the mean of ``error`` (m, hand position after the step, untimed)
    over the last 90 % of the steps."""
    times, errors = np.zeros(steps), np.zeros(steps)
    for k in range(steps):
        t0 = time.perf_counter_ns()
        step(k)
        times[k] = (time.perf_counter_ns() - t0) * 1e-3
        errors[k] = error(k)
    return times, float(np.mean(errors[steps // 10 :]))


def hand_error(robot: RobotModel, frame: str, start: pin.SE3) -> Callable[[np.ndarray, int], float]:
    """Distance (m) of the hand at q from the target of step k, by a forward kinematics of its own."""
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id(frame)

    def error(q: np.ndarray, k: int) -> float:
        pin.framesForwardKinematics(model, data, q)
        return float(np.linalg.norm(data.oMf[fid].translation - target_at(start, k).translation))

    return error


def bench_floor(robot: RobotModel, frame: str, steps: int) -> tuple[np.ndarray, float]:
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(frame)
    q = robot.default_q.copy()

    def step(k: int) -> None:
        pin.forwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)

    return timed(steps, step, lambda k: 0.0)


def bench_taskqp(robot: RobotModel, frame: str, steps: int, backend: str) -> tuple[np.ndarray, float]:
    config = ControllerConfig.model_validate(
        {
            "robot": robot.module.name,
            "timestep": DT,
            "solver": {"backend": backend},
            "tasks": [
                {"type": "transform", "name": "hand", "frame": frame, "stiffness": 400.0, "weight": 1.0},
                {"type": "posture", "stiffness": 10.0, "weight": 1e-3},
            ],
            "constraints": [{"type": "joint_limits"}],
        }
    )
    ctrl = Controller(config, robot=robot)
    ctrl.start()
    hand = ctrl.tasks["hand"]
    fid = robot.frame_id(frame)
    start = ctrl.state.frame_placement(fid).copy()
    error = hand_error(robot, frame, start)

    def step(k: int) -> None:
        hand.set_target(target_at(start, k))
        # Feed-forward in the hand's own axes (the transform task's velocity is its body twist).
        rotation_t = ctrl.state.frame_placement(fid).rotation.T
        velocity, acceleration = target_motion(k)
        hand.ref_velocity[:3] = rotation_t @ velocity
        hand.ref_acceleration[:3] = rotation_t @ acceleration
        ctrl.step()

    result = timed(steps, step, lambda k: error(ctrl.q_d, k))
    assert ctrl.solver_failures == 0, f"taskqp/{backend}: {ctrl.solver_failures} failed steps"
    return result


def bench_pink(robot: RobotModel, frame: str, steps: int) -> tuple[np.ndarray, float]:
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask, PostureTask

    model = robot.model
    configuration = pink.Configuration(model, model.createData(), robot.default_q.copy())
    hand = FrameTask(frame, position_cost=1.0, orientation_cost=1.0)
    posture = PostureTask(cost=1e-3)
    posture.set_target(robot.default_q.copy())
    start = configuration.get_transform_frame_to_world(frame).copy()
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    error = hand_error(robot, frame, start)

    def step(k: int) -> None:
        hand.set_target(target_at(start, k))
        velocity = pink.solve_ik(configuration, [hand, posture], DT, solver="daqp", limits=limits)
        configuration.integrate_inplace(velocity, DT)

    return timed(steps, step, lambda k: error(configuration.q, k))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    print(
        f"{args.steps} steps, dt {DT * 1e3:.0f} ms; µs per step, median / p99; ratio = median / floor median"
    )
    print(f"{'robot':7s} {'what':22s} {'median':>8s} {'p99':>8s} {'ratio':>6s} {'hand error':>11s}")
    for name, frame in HANDS.items():
        robot = load_robot(name)
        floor, _ = bench_floor(robot, frame, args.steps)
        runs = {
            "floor (pinocchio)": (floor, 0.0),
            "taskqp, proxsuite": bench_taskqp(robot, frame, args.steps, "proxsuite"),
            "taskqp, daqp": bench_taskqp(robot, frame, args.steps, "daqp"),
            "pink, daqp": bench_pink(robot, frame, args.steps),
        }
        base = np.median(floor)
        for what, (times, error) in runs.items():
            print(
                f"{name:7s} {what:22s} {np.median(times):8.1f} {np.percentile(times, 99):8.1f} "
                f"{np.median(times) / base:6.1f} {error * 1e3:8.2f} mm"
            )


if __name__ == "__main__":
    main()
