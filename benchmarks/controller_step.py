"""One controller step on pepper: posture + position task + joint_limits + self-collision (22 pairs).

Prints median and p99 (µs) of the whole step and of each stage, next to the raw floor: the
pinocchio, coal, RNEA and solver calls such a step cannot avoid, measured in the same run.

    python benchmarks/controller_step.py [--steps 5000] [--backend proxsuite]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from taskqp.config import ControllerConfig
from taskqp.controller import STAGES, Controller
from taskqp.solver.backends import proxsuite_data


def stats(samples: list[float] | np.ndarray) -> str:
    a = np.asarray(samples)
    return f"{np.median(a):8.1f} {np.percentile(a, 99):8.1f}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--backend", default="proxsuite")
    args = parser.parse_args()
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": 0.012,
            "solver": {"backend": args.backend},
            "tasks": [
                {"type": "posture", "stiffness": 10.0, "weight": 1.0},
                {"type": "position", "name": "hand", "frame": "l_wrist", "stiffness": 20.0, "weight": 50.0},
            ],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
        }
    )
    ctrl = Controller(config)
    ctrl.start()
    hand = ctrl.tasks["hand"]
    centre = np.array([0.15, 0.12, 0.80])  # m, in front of the torso: the hand passes near the body
    total, stage = [], {s: [] for s in STAGES}
    active_rows = []
    for k in range(args.steps):
        hand.target.translation = centre + 0.12 * np.array(
            [np.cos(k * 0.01), np.sin(k * 0.013), np.sin(k * 0.007)]
        )
        t0 = time.perf_counter_ns()
        ctrl.step()
        total.append((time.perf_counter_ns() - t0) * 1e-3)
        for s in STAGES:
            stage[s].append(ctrl.timings[s])
        active_rows.append(ctrl.qp.constraint_rows[1].rows)
    sc = ctrl.constraints["self_collision"]

    # The floor: the library calls alone, on the same robot and states.
    model, data = ctrl.robot.model, ctrl.robot.model.createData()
    geom = ctrl.robot.geometry_model
    gdata = ctrl.robot.geometry_data()
    nv = ctrl.robot.nv
    q, v, a = ctrl.q_d.copy(), ctrl.qdot_d.copy(), np.zeros(nv)
    problem = ctrl.qp.problem.copy()
    import proxsuite

    qp = proxsuite.proxqp.dense.QP(nv, 0, problem.m, True)
    qp.init(*proxsuite_data(problem))
    fid = model.getFrameId("l_wrist")
    floor = []
    for _ in range(args.steps):
        t0 = time.perf_counter_ns()
        pin.forwardKinematics(model, data, q, v, a)
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        pin.computeDistances(geom, gdata)
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        qp.update(*proxsuite_data(problem))
        qp.solve()
        pin.rnea(model, data, q, v, a)
        floor.append((time.perf_counter_ns() - t0) * 1e-3)

    print(
        f"pepper: {nv} joints, {len(sc.pairs)} self-collision pairs, "
        f"backend {args.backend}, {args.steps} steps"
    )
    print(
        f"self-collision rows active: mean {np.mean(active_rows):.2f}, max {max(active_rows)}; "
        f"solver failures {ctrl.solver_failures}"
    )
    print(f"{'stage':14s} {'median':>8s} {'p99':>8s}   (µs)")
    print(f"{'step (total)':14s} {stats(total)}")
    for s in STAGES:
        print(f"{'  ' + s:14s} {stats(stage[s])}")
    print(f"{'raw floor':14s} {stats(floor)}")
    print(f"ratio step/floor (medians): {np.median(total) / np.median(floor):.2f}")


if __name__ == "__main__":
    main()
