"""self_collision: contract kit, and pepper's hands driven into its torso and into each other."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.testing import check_constraint
from tests.conftest import robot


@pytest.mark.parametrize("robot_name", ["pepper", "panda", "talos"])
def test_contract(robot_name: str) -> None:
    check_constraint("self_collision", {}, robot(robot_name))


def test_distance_rows_predict_the_distance_rate() -> None:
    """J_d q̇ of an active pair matches the finite-difference rate of the coal distance.

    Checked on pairs with a sphere, whose nearest points are unique: between two flat faces the
    witness points are arbitrary and the rate through them is only approximate.
    """
    import coal

    model = robot("pepper")
    from taskqp.constraints.self_collision import SelfCollision, SelfCollisionConfig
    from taskqp.robot.state import RobotState

    c = SelfCollision(SelfCollisionConfig(type="self_collision"), model, 0.01)
    c.d_i[:] = 0.5  # m: make every pair active (pepper's module sets 0.03 per pair)
    state = RobotState(model)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(30):
        q = np.clip(model.default_q + rng.normal(0, 0.2, model.nv), model.limits.lower, model.limits.upper)
        v = rng.normal(0, 0.5, model.nv)
        state.update(q, v)
        rows = c.update(state)
        if rows.rows == 0:
            continue
        distances = c.distances.copy()
        active = np.flatnonzero(distances < c.d_i)
        h = 1e-4  # coal's distance is exact to ~1e-9 m: a smaller step would measure its noise
        state.update(q + h * v, v)
        c.update(state)
        plus = c.distances.copy()
        state.update(q - h * v, v)
        c.update(state)
        minus = c.distances.copy()
        state.update(q, v)
        rows = c.update(state)
        assert rows.matrix is not None
        rates = rows.matrix @ v
        geom = model.geometry_model
        for k, pair in enumerate(active):
            cp = geom.collisionPairs[c.pairs[pair].geometry_pair_index]
            shapes = (geom.geometryObjects[cp.first].geometry, geom.geometryObjects[cp.second].geometry)
            if distances[pair] > 1e-3 and any(isinstance(g, coal.Sphere) for g in shapes):
                fd = (plus[pair] - minus[pair]) / (2 * h)
                assert abs(fd - rates[k]) < 1e-4 * max(1.0, abs(fd)), (pair, fd, rates[k])
                checked += 1
    assert checked > 10


TARGETS = {
    # arms swung across the body: hands into the torso and into each other
    "hands_into_torso": {
        "LShoulderPitch": 0.3,
        "LShoulderRoll": 0.0087,
        "LElbowYaw": -1.5,
        "LElbowRoll": -1.56,
        "RShoulderPitch": 0.3,
        "RShoulderRoll": -0.0087,
        "RElbowYaw": 1.5,
        "RElbowRoll": 1.56,
    },
    "hands_together": {
        "LShoulderPitch": 0.0,
        "LShoulderRoll": 0.0087,
        "LElbowYaw": 0.0,
        "LElbowRoll": -1.4,
        "RShoulderPitch": 0.0,
        "RShoulderRoll": -0.0087,
        "RElbowYaw": 0.0,
        "RElbowRoll": 1.4,
    },
    "hands_down_to_pelvis": {
        "LShoulderPitch": 1.9,
        "LShoulderRoll": 0.0087,
        "LElbowYaw": -1.0,
        "LElbowRoll": -1.5,
        "RShoulderPitch": 1.9,
        "RShoulderRoll": -0.0087,
        "RElbowYaw": 1.0,
        "RElbowRoll": 1.5,
    },
}


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_pepper_hands_stay_apart(target: str) -> None:
    model = robot("pepper")
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": 0.012,
            "tasks": [{"type": "posture", "stiffness": 25.0, "target": TARGETS[target]}],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
        }
    )
    ctrl = Controller(config, robot=model)
    ctrl.start()
    sc = ctrl.constraints["self_collision"]
    minimum = np.full(len(sc.pairs), np.inf)
    for _ in range(600):
        ctrl.step()
        np.minimum(minimum, sc.distances, out=minimum)
    ctrl.state.update(ctrl.q_d, ctrl.qdot_d)
    sc.update(ctrl.state)
    np.minimum(minimum, sc.distances, out=minimum)
    assert ctrl.solver_failures == 0
    worst = int(np.argmin(minimum - sc.d_s))
    assert minimum[worst] >= sc.d_s[worst] - 1e-3, (sc.pairs[worst], minimum[worst])
    # the target really pushes pairs into the interaction zone (else the test proves nothing)
    assert np.any(minimum < sc.d_i), minimum
