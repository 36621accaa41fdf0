"""What ``taskqp robots NAME`` prints: a robot module as the controller sees it.

Joints with their limits, frames split into links and joints, the self-collision pairs with their
distance at the default posture, and where every link is at the default posture.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from taskqp.errors import display_path
from taskqp.robot.model import RobotModel

_KIND = {
    pin.FrameType.BODY: "links",
    pin.FrameType.JOINT: "joints",
    pin.FrameType.FIXED_JOINT: "fixed joints",
    pin.FrameType.OP_FRAME: "operational frames",
    pin.FrameType.SENSOR: "sensors",
}


def frames_by_kind(robot: RobotModel) -> dict[str, list[str]]:
    """Frame names by kind ("links", "joints", ...), in model order; the universe frame left out."""
    out: dict[str, list[str]] = {kind: [] for kind in _KIND.values()}
    for frame in list(robot.model.frames)[1:]:
        out[_KIND[frame.type]].append(frame.name)
    return out


def pair_distances(robot: RobotModel, q: np.ndarray) -> dict[tuple[str, str], float]:
    """m, the smallest distance between the geometries of each self-collision link pair at ``q``."""
    geom = robot.geometry_model
    data, gdata = robot.model.createData(), robot.geometry_data()
    pin.computeDistances(robot.model, data, geom, gdata, q)
    out: dict[tuple[str, str], float] = {}
    for pair in robot.collision_pairs:
        d = gdata.distanceResults[pair.geometry_pair_index].min_distance
        key = (pair.body1, pair.body2)
        out[key] = min(out.get(key, np.inf), d)
    return out


def describe(robot: RobotModel) -> list[str]:
    """The lines of the inspection."""
    m, lim = robot.module, robot.limits
    lines = [f"{m.name}: {robot.nv} controlled joints, URDF {display_path(m.urdf_path)}"]
    lines.append("joints (lower, upper rad; velocity rad/s; acceleration rad/s²; effort N·m; default rad):")
    for i, name in enumerate(robot.joint_names):
        lines.append(
            f"  {name:24s} {lim.lower[i]:8.4f} {lim.upper[i]:8.4f} {lim.velocity[i]:8.4g} "
            f"{lim.acceleration[i]:8.4g} {lim.effort[i]:8.4g} {robot.default_q[i]:8.4f}"
        )
    for kind, names in frames_by_kind(robot).items():
        if names:
            lines.append(f"{kind} ({len(names)}): {', '.join(names)}")
    distances = pair_distances(robot, robot.default_q)
    lines.append(
        f"self-collision ({m.self_collision.mode}): {len(distances)} link pairs, "
        f"{len(robot.collision_pairs)} geometry pairs; distance at the default posture (mm):"
    )
    lines += [f"  {a} – {b}: {1e3 * d:.1f}" for (a, b), d in distances.items()]
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.default_q)
    lines.append("link (and module frame) positions at the default posture (m, world x y z):")
    links = frames_by_kind(robot)["links"]
    for name in [*links, *(f for f in m.frames if f not in links)]:
        x, y, z = data.oMf[robot.frame_id(name)].translation
        lines.append(f"  {name:24s} {x:8.4f} {y:8.4f} {z:8.4f}")
    return lines
