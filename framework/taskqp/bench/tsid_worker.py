"""TSID on a bench problem, run by the Python of TSID's own venv (``python tsid_worker.py PROBLEM.json``).

Standalone on purpose: it imports neither taskqp nor taskqp's pinocchio (TSID 1.7.1 needs pinocchio
3.4, see :mod:`taskqp.bench.peers`). It receives the problem as JSON — URDF, controlled joints, the
locked joints' posture, limits, gains, the hand target motion — and prints JSON: µs per step and the
mean hand position error (m). One step is what a TSID user runs each cycle: set the SE3 reference,
``computeProblemData``, solve (eiquadprog, TSID's fast HQP solver), read q̈, integrate.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np
import pinocchio as pin
import tsid.tsid_pywrap as tsid


def main(path: str) -> int:
    with open(path) as f:
        spec = json.load(f)
    full = pin.buildModelFromUrdf(spec["urdf"])
    q_full = pin.neutral(full)
    for name, value in spec["default_posture"].items():
        q_full[full.joints[full.getJointId(name)].idx_q] = value
    q_full = np.clip(q_full, full.lowerPositionLimit, full.upperPositionLimit)
    names = [full.names[i] for i in range(1, full.njoints)]
    locked = [full.getJointId(n) for n in names if n not in spec["joints"]]
    model = pin.buildReducedModel(full, locked, q_full) if locked else full
    joints = [model.names[i] for i in range(1, model.njoints)]
    if joints != spec["joints"]:
        print(json.dumps({"error": f"joint order differs: {joints}"}))
        return 1
    robot = tsid.RobotWrapper(model, tsid.FIXED_BASE_SYSTEM, False)  # the 2-argument form is floating
    dt = spec["timestep"]
    q, v = np.array(spec["q0"]), np.zeros(model.nv)
    form = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    form.computeProblemData(0.0, q, v)

    hand = tsid.TaskSE3Equality("hand", robot, spec["frame"])
    hand.setKp(spec["hand_stiffness"] * np.ones(6))
    hand.setKd(2.0 * math.sqrt(spec["hand_stiffness"]) * np.ones(6))
    form.addMotionTask(hand, spec["hand_weight"], 1, 0.0)
    posture = tsid.TaskJointPosture("posture", robot)
    posture.setKp(spec["posture_stiffness"] * np.ones(model.nv))
    posture.setKd(2.0 * math.sqrt(spec["posture_stiffness"]) * np.ones(model.nv))
    form.addMotionTask(posture, spec["posture_weight"], 1, 0.0)
    bounds = tsid.TaskJointPosVelAccBounds("bounds", robot, dt, False)
    bounds.setPositionBounds(np.array(spec["lower"]), np.array(spec["upper"]))
    bounds.setVelocityBounds(np.array(spec["velocity"]))
    bounds.setAccelerationBounds(np.array(spec["acceleration"]))
    form.addMotionTask(bounds, 1.0, 0, 0.0)

    posture_ref = tsid.TrajectoryEuclidianConstant("posture", q.copy())
    posture.setReference(posture_ref.computeNext())
    data = form.data()
    fid = model.getFrameId(spec["frame"])
    pin.framesForwardKinematics(model, data, q)
    start = data.oMf[fid].copy()
    hand_ref = tsid.TrajectorySE3Constant("hand", start)
    solver = tsid.SolverHQuadProgFast("qp")
    solver.resize(form.nVar, form.nEq, form.nIn)

    amplitude, omega, phase = (np.array(spec["motion"][k]) for k in ("amplitude", "omega", "phase"))
    centre = start.translation - amplitude * np.sin(phase)
    check = model.createData()
    steps = spec["steps"]
    times, errors, failed = np.zeros(steps), np.zeros(steps), 0
    target = start.copy()
    for k in range(steps):
        target.translation = centre + amplitude * np.sin(omega * k * dt + phase)
        t0 = time.perf_counter_ns()
        hand_ref.setReference(target)
        hand.setReference(hand_ref.computeNext())
        problem = form.computeProblemData(k * dt, q, v)
        sol = solver.solve(problem)
        if sol.status != 0:
            failed += 1
        else:
            a = form.getAccelerations(sol)
            v += a * dt
            q = pin.integrate(model, q, v * dt)
        times[k] = (time.perf_counter_ns() - t0) * 1e-3
        pin.framesForwardKinematics(model, check, q)
        errors[k] = np.linalg.norm(check.oMf[fid].translation - target.translation)
    print(
        json.dumps(
            {
                "times_us": times.tolist(),
                "hand_error_m": float(np.mean(errors[steps // 10 :])),
                "failed": failed,
                "versions": {"tsid": getattr(tsid, "__version__", "1.7.1"), "pinocchio": pin.__version__},
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
