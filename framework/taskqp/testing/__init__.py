"""The contract kit: checks any task, constraint, plugin or robot module must pass.

Third-party authors call these from their own pytest suites; taskqp's built-ins are tested with
exactly the same functions. Each raises ``AssertionError`` saying which check failed, where (sample
and seed, or step), which column, row or joint, and by how much.

    from taskqp.testing import check_task
    def test_my_task():
        check_task("my_task", {"frame": "l_wrist"}, robot="pepper")
"""

from __future__ import annotations

import numpy as np

from taskqp.robot.model import load_robot
from taskqp.robot.state import RobotState
from taskqp.testing.constraint import check_constraint
from taskqp.testing.plugin import check_plugin
from taskqp.testing.task import check_task

__all__ = ["check_constraint", "check_plugin", "check_robot_module", "check_task"]


def check_robot_module(name_or_path: str) -> None:
    """Loads; limits ordered and finite where positions are; default posture inside the limits;
    frames exist; no self-collision pair closer than its safety distance at the default posture."""
    import pinocchio as pin

    from taskqp.constraints.self_collision import SelfCollisionConfig

    robot = load_robot(name_or_path)
    lim = robot.limits
    assert robot.nv == len(robot.joint_names) > 0
    assert np.all(lim.lower < lim.upper), "lower limits must be below upper limits"
    assert np.all(lim.acceleration > 0) and np.all(lim.velocity > 0) and np.all(lim.effort > 0)
    assert np.all((robot.default_q >= lim.lower) & (robot.default_q <= lim.upper)), (
        "default posture outside limits"
    )
    for frame in robot.module.frames:
        robot.frame_id(frame)
    state = RobotState(robot)
    geom, gdata = state.geometry()
    pin.computeDistances(geom, gdata)
    default_safety = SelfCollisionConfig(type="self_collision").safety_distance
    for pair in robot.collision_pairs:
        d = gdata.distanceResults[pair.geometry_pair_index].min_distance
        safety = pair.safety_distance if pair.safety_distance is not None else default_safety
        assert d > safety, (
            f"{pair.body1}–{pair.body2} at {d:.4f} m at the default posture (safety {safety} m)"
        )
