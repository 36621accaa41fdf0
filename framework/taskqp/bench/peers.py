"""Peers on the same problem in the same run: pink here, TSID in a venv of its own.

The problem is a case's (posture + 6-D hand task following the case's motion + joint limits, same
timestep and steps, same start posture), made equivalent as far as each library allows:

* **TSID** 1.7.1 (acceleration level, like taskqp): ``TaskSE3Equality`` with taskqp's hand stiffness and
  critical damping, weight 1; ``TaskJointPosture`` with taskqp's posture stiffness and weight;
  ``TaskJointPosVelAccBounds`` with the robot module's position, velocity and acceleration limits;
  eiquadprog. No feed-forward in either. TSID's wheels need pinocchio 3.4 (the 1.10 wheel does not build
  here), which cannot share a process with taskqp's pinocchio 4: :func:`tsid_venv` creates
  ``~/.cache/taskqp-bench/tsid`` once (``pip install`` of the pins below) and :func:`run_tsid` runs
  ``tsid_worker.py`` there as a subprocess.
* **pink** (velocity-level IK, the ``bench`` extra): ``FrameTask`` (position and orientation cost 1),
  ``PostureTask`` (cost = taskqp's posture weight), configuration and velocity limits, DAQP; pink has no
  acceleration level, so its step is an IK step integrated at the same timestep.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from taskqp.bench.cases import Case, hand_target
from taskqp.robot.model import RobotModel

TSID_PINS = ["tsid==1.7.1", "pin==3.4.0", "cmeel-urdfdom==4.0.1", "cmeel-tinyxml2==10.0.0"]
WORKER = Path(__file__).with_name("tsid_worker.py")


def tsid_venv(cache: Path | None = None) -> Path:
    """The Python of TSID's venv, created (a few minutes, once) when missing."""
    root = cache or Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "taskqp-bench" / "tsid"
    python = root / "bin" / "python"
    marker = root / "taskqp-pins.txt"
    if python.exists() and marker.exists() and marker.read_text() == "\n".join(TSID_PINS):
        return python
    subprocess.run([sys.executable, "-m", "venv", "--clear", str(root)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", *TSID_PINS], check=True)
    marker.write_text("\n".join(TSID_PINS))
    return python


def _summary(times: np.ndarray, error: float, failed: int) -> dict[str, Any]:
    return {
        "median_us": float(np.median(times)),
        "p99_us": float(np.percentile(times, 99)),
        "max_us": float(np.max(times)),
        "hand_error_m": error,
        "failed": failed,
    }


def run_tsid(case: Case, robot: RobotModel, config: Any, steps: int, python: Path) -> dict[str, Any]:
    tasks = {t["type"]: t for t in config.tasks}
    lim = robot.limits
    spec = {
        "urdf": str(robot.module.urdf_path),
        "joints": robot.joint_names,
        "default_posture": dict(robot.module.default_posture),
        "q0": robot.default_q.tolist(),
        "frame": case.frame,
        "timestep": case.timestep,
        "steps": steps,
        "hand_stiffness": tasks["transform"]["stiffness"],
        "hand_weight": tasks["transform"]["weight"],
        "posture_stiffness": tasks["posture"]["stiffness"],
        "posture_weight": tasks["posture"]["weight"],
        "lower": lim.lower.tolist(),
        "upper": lim.upper.tolist(),
        "velocity": np.where(np.isfinite(lim.velocity), lim.velocity, 1e6).tolist(),
        "acceleration": lim.acceleration.tolist(),
        "motion": {
            "amplitude": case.motion.amplitude,
            "omega": case.motion.omega,
            "phase": case.motion.phase,
        },
    }
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(spec, f)
    try:
        done = subprocess.run([str(python), str(WORKER), f.name], capture_output=True, text=True, timeout=600)
    finally:
        os.unlink(f.name)
    if done.returncode != 0:
        tail = (done.stdout + done.stderr).strip().splitlines()[-1:] or ["no output"]
        return {"error": f"tsid worker exited {done.returncode}: {tail[0]}"}
    out = json.loads(done.stdout)
    result = _summary(np.array(out["times_us"]), out["hand_error_m"], out["failed"])
    result["versions"] = out["versions"]
    return result


def run_pink(case: Case, robot: RobotModel, config: Any, steps: int) -> dict[str, Any]:
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask, PostureTask

    model = robot.model
    weight = next(t["weight"] for t in config.tasks if t["type"] == "posture")
    configuration = pink.Configuration(model, model.createData(), robot.default_q.copy())
    hand = FrameTask(case.frame, position_cost=1.0, orientation_cost=1.0)
    posture = PostureTask(cost=weight)
    posture.set_target(robot.default_q.copy())
    start = configuration.get_transform_frame_to_world(case.frame).copy()
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    times, errors, failed = np.zeros(steps), np.zeros(steps), 0
    for k in range(steps):
        target = hand_target(case, start, k * case.timestep)
        t0 = time.perf_counter_ns()
        hand.set_target(target)
        try:
            velocity = pink.solve_ik(
                configuration, [hand, posture], case.timestep, solver="daqp", limits=limits
            )
            configuration.integrate_inplace(velocity, case.timestep)
        except Exception:  # pink raises its own NoSolutionFound; the step holds
            failed += 1
        times[k] = (time.perf_counter_ns() - t0) * 1e-3
        here = configuration.get_transform_frame_to_world(case.frame)
        errors[k] = np.linalg.norm(here.translation - target.translation)
    return _summary(times, float(np.mean(errors[steps // 10 :])), failed)
