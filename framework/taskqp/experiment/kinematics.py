"""What a push did to the arm, from the true joint angles (``interface.truth.q.*``) and the push's
scripted point and direction: the true external joint torque τ_ext = Jᵀf and the push point's travel."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from taskqp.experiment.metrics import TRUTH, Columns, PushSpec, summed, windows
from taskqp.robot.model import RobotModel, load_robot


@functools.cache
def robot_model(name: str) -> RobotModel:
    """The controller's robot model, loaded once per process (every run of an experiment needs it)."""
    return load_robot(name)


def push_kinematics(
    robot: RobotModel, log: Columns, pushes: Sequence[PushSpec], joints: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """(samples, joints) τ_ext (N·m, 0 outside pushes) and, per push, the travel (m) of its point
    along its direction from the push's first to its last sample."""
    n = len(log["t"])
    applied = summed(log, "external", n)  # N, the magnitude; the direction is the scripted one
    q = np.stack([np.asarray(log[f"{TRUTH}q.{j}"], dtype=float) for j in robot.joint_names], axis=1)
    columns = [robot.joint_index(j) for j in joints]
    model, data = robot.model, robot.model.createData()
    torque = np.zeros((n, len(joints)))
    travel = np.zeros(len(pushes))
    for i, ((start, stop), push) in enumerate(zip(windows(log, pushes), pushes, strict=True)):
        frame = robot.frame_id(push.link)
        direction = np.asarray(push.direction)
        ends = []
        for k in range(start, min(stop, n)):
            pin.forwardKinematics(model, data, q[k])
            pin.updateFramePlacements(model, data)
            placement = data.oMf[frame]
            offset = placement.rotation @ np.asarray(push.point)  # m, world axes, from the frame origin
            jac = pin.computeFrameJacobian(model, data, q[k], frame, pin.LOCAL_WORLD_ALIGNED)
            linear = jac[:3] - pin.skew(offset) @ jac[3:]  # the point's Jacobian
            torque[k] = (linear.T @ (applied[k] * direction))[columns]
            if k in (start, min(stop, n) - 1):
                ends.append(placement.translation + offset)
        travel[i] = float((ends[-1] - ends[0]) @ direction) if ends else 0.0
    return torque, travel
