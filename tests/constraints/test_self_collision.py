"""self_collision: contract kit, and pepper's hands driven into its torso and into each other."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.robot.model import RobotModel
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


def run_pepper(target: str, stiffness: float, **collision: float) -> tuple[Controller, np.ndarray, int]:
    """600 steps toward ``target``: the controller, each pair's smallest distance, relaxed rows."""
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": 0.012,
            "tasks": [{"type": "posture", "stiffness": stiffness, "target": TARGETS[target]}],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision", **collision}],
        }
    )
    ctrl = Controller(config, robot=robot("pepper"))
    ctrl.start()
    sc = ctrl.constraints["self_collision"]
    minimum = np.full(len(sc.pairs), np.inf)
    relaxed = 0
    for _ in range(600):
        ctrl.step()
        relaxed += ctrl.qp.relaxed_rows
        np.minimum(minimum, sc.distances, out=minimum)
    ctrl.state.update(ctrl.q_d, ctrl.qdot_d)
    sc.update(ctrl.state)
    np.minimum(minimum, sc.distances, out=minimum)
    return ctrl, minimum, relaxed


@pytest.mark.parametrize("stiffness", [25.0, 100.0, 400.0])
@pytest.mark.parametrize("target", sorted(TARGETS))
def test_pepper_hands_stay_apart(target: str, stiffness: float) -> None:
    """Stiffness 400 moved the hands ~20 mm (d_i − d_s) per step: rows that appeared only inside d_i
    came a step too late (6.7 mm below d_s, 4 rows silently relaxed)."""
    ctrl, minimum, relaxed = run_pepper(target, stiffness)
    sc = ctrl.constraints["self_collision"]
    assert ctrl.solver_failures == 0
    assert relaxed == 0
    assert sc.saturated_total == 0  # and no row ever needed the box's full deceleration
    worst = int(np.argmin(minimum - sc.d_s))
    assert minimum[worst] >= sc.d_s[worst] - 1e-3, (sc.pairs[worst], minimum[worst])
    # the target really pushes pairs into the interaction zone (else the test proves nothing)
    assert np.any(minimum < sc.d_i), minimum


def test_the_braking_row_alone_stops_the_hands() -> None:
    """With a damper too weak to matter (ξ = 100 m/s), the braking row alone keeps d ≥ d_s.

    (Not for "hands_together": there two box faces turn against each other, the nearest corner
    closes faster than the witness point's rate says, and only the damper's early start keeps it.)"""
    ctrl, minimum, relaxed = run_pepper("hands_down_to_pelvis", 400.0, damping=100.0)
    sc = ctrl.constraints["self_collision"]
    assert ctrl.solver_failures == 0 and relaxed == 0
    worst = int(np.argmin(minimum - sc.d_s))
    assert minimum[worst] >= sc.d_s[worst] - 1e-3, (sc.pairs[worst], minimum[worst])


def test_a_fast_pair_enters_the_damper_before_its_interaction_distance() -> None:
    """A pair outside d_i but closing in faster than (d − d_i)/lookahead already has its damper."""
    from taskqp.constraints.self_collision import SelfCollision, SelfCollisionConfig
    from taskqp.robot.state import RobotState

    model = robot("pepper")
    ahead = SelfCollision(SelfCollisionConfig(type="self_collision", lookahead=0.3), model, 0.012)
    now = SelfCollision(SelfCollisionConfig(type="self_collision", lookahead=0.0), model, 0.012)
    state = RobotState(model)
    q, v = model.default_q.copy(), np.zeros(model.nv)
    for joint, value in TARGETS["hands_together"].items():  # 70 % of the way, moving on toward it
        i = model.joint_index(joint)
        q[i] = 0.7 * value + 0.3 * model.default_q[i]
        v[i] = value - model.default_q[i]
    state.update(q, v)
    rows_ahead, rows_now = ahead.update(state), now.update(state)
    assert rows_ahead.matrix is not None and rows_now.matrix is not None
    d_dot = rows_ahead.matrix @ v
    early = (ahead.distances > ahead.d_i) & (ahead.distances + d_dot * 0.3 < ahead.d_i)
    assert early.any(), (ahead.distances, d_dot)
    assert rows_ahead.row_lower is not None and rows_now.row_lower is not None
    assert np.all(rows_ahead.row_lower[early] > rows_now.row_lower[early])


Z1 = str(Path(__file__).resolve().parents[1] / "data" / "z1.yaml")


class MeshDistances:
    """Fresh coal distances between the URDF's ORIGINAL collision meshes (no hull), at q."""

    def __init__(self, model: RobotModel) -> None:
        import pinocchio as pin

        full = pin.buildModelFromUrdf(str(model.module.urdf_path))
        geom = pin.buildGeomFromUrdf(
            full,
            str(model.module.urdf_path),
            pin.GeometryType.COLLISION,
            package_dirs=[str(p) for p in model.module.package_paths],
        )
        locked = [full.getJointId(n) for n in full.names[1:] if n not in model.joint_names]
        q_full = pin.neutral(full)  # the locked gripper joint at 0, as the module's default posture
        self.model, self.geom = pin.buildReducedModel(full, geom, locked, q_full)
        self.data = self.model.createData()
        hulls = model.geometry_model
        self.pairs = []
        for pair in model.collision_pairs:
            cp = hulls.collisionPairs[pair.geometry_pair_index]
            names = hulls.geometryObjects[cp.first].name, hulls.geometryObjects[cp.second].name
            self.pairs.append(tuple(self.geom.getGeometryId(n) for n in names))

    def __call__(self, q: np.ndarray) -> np.ndarray:
        import coal
        import pinocchio as pin

        pin.forwardKinematics(self.model, self.data, q)
        gdata = pin.GeometryData(self.geom)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, gdata)
        out = []
        for a, b in self.pairs:
            ma, mb = gdata.oMg[a], gdata.oMg[b]
            out.append(
                coal.distance(
                    self.geom.geometryObjects[a].geometry,
                    coal.Transform3s(ma.rotation, ma.translation),
                    self.geom.geometryObjects[b].geometry,
                    coal.Transform3s(mb.rotation, mb.translation),
                    coal.DistanceRequest(),
                    coal.DistanceResult(),
                )
            )
        return np.array(out)


@pytest.mark.parametrize("backend", ["proxsuite", "daqp"])
def test_a_mesh_robot_driven_into_itself_keeps_every_pair(backend: str) -> None:
    """Z1 (meshes we did not write): the wrist driven at stiffness 400 into the base. Every step, the
    commanded configuration's distances between the ORIGINAL meshes, computed fresh, stay ≥ d_s − 1 mm."""
    model = robot(Z1)
    config = ControllerConfig.model_validate(
        {
            "robot": Z1,
            "timestep": 0.01,
            "solver": {"backend": backend},
            "tasks": [
                {"type": "position", "frame": "link06", "position": [0.0, 0.0, 0.03], "stiffness": 400.0},
                {"type": "posture", "stiffness": 1.0, "weight": 0.01},
            ],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
        }
    )
    ctrl = Controller(config, robot=model)
    ctrl.start()
    sc = ctrl.constraints["self_collision"]
    meshes = MeshDistances(model)
    closest = np.full(len(sc.pairs), np.inf)
    for _ in range(300):
        ctrl.step()
        assert ctrl.qp.relaxed_rows == 0
        np.minimum(closest, meshes(ctrl.q_d), out=closest)
    assert ctrl.solver_failures == 0
    worst = int(np.argmin(closest - sc.d_s))
    assert closest[worst] >= sc.d_s[worst] - 1e-3, (sc.pairs[worst], closest[worst])
    assert np.any(closest < sc.d_i), closest  # the drive really reached the zone


def test_distances_do_not_depend_on_the_path() -> None:
    """Along a random walk of the Z1, each step's distances equal a fresh query's at the same q
    (pinocchio's default GJK warm start made them differ by up to 61 mm on a non-convex point set)."""
    import coal

    from taskqp.constraints.self_collision import SelfCollision, SelfCollisionConfig
    from taskqp.robot.state import RobotState

    model = robot(Z1)
    c = SelfCollision(SelfCollisionConfig(type="self_collision"), model, 0.01)
    state = RobotState(model)
    geom = model.geometry_model
    rng = np.random.default_rng(0)
    q = model.default_q.copy()
    for _ in range(300):
        q = np.clip(q + rng.normal(0.0, 0.05, model.nv), model.limits.lower, model.limits.upper)
        state.update(q, np.zeros(model.nv))
        c.update(state)
        fresh_state = RobotState(model)
        fresh_state.update(q, np.zeros(model.nv))
        fresh = SelfCollision(SelfCollisionConfig(type="self_collision"), model, 0.01)
        fresh.update(fresh_state)
        assert np.array_equal(c.distances, fresh.distances)
        _, gdata = fresh_state.geometry()
        for k, pair in enumerate(c.pairs):  # and coal itself, called once with a new request
            cp = geom.collisionPairs[pair.geometry_pair_index]
            ma, mb = gdata.oMg[cp.first], gdata.oMg[cp.second]
            d = coal.distance(
                geom.geometryObjects[cp.first].geometry,
                coal.Transform3s(ma.rotation, ma.translation),
                geom.geometryObjects[cp.second].geometry,
                coal.Transform3s(mb.rotation, mb.translation),
                coal.DistanceRequest(),
                coal.DistanceResult(),
            )
            assert c.distances[k] == pytest.approx(d, abs=1e-5)
