"""The MuJoCo model built from the URDF agrees with pinocchio's reading of the same URDF.

With the backlash gaps at 0 the simulated robot is the rigid URDF robot: link poses, inertias and
gravity torques must match to numerical precision, or the model building is wrong.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from taskqp.errors import ConfigError
from taskqp.robot.model import RobotModel
from taskqp.robot.module import CollisionPair, LimitOverride, RobotModule, SelfCollision, load_robot_module
from taskqp.sim.config import SimConfig
from taskqp.sim.model import SimModel, build_model

ROOT = Path(__file__).resolve().parents[2]
PEPPER_SIM = ROOT / "etc" / "sim" / "pepper.yaml"
N_CONFIGS = 25


def _panda_config() -> SimConfig:
    """Pepper's actuation with the joint overrides dropped (they name Pepper's joints)."""
    pepper = SimConfig.load(PEPPER_SIM)
    return pepper.model_copy(update={"actuators": pepper.actuators.model_copy(update={"joints": {}})})


@pytest.fixture(scope="module", params=["pepper", "panda"])
def robot(request: pytest.FixtureRequest) -> tuple[RobotModule, SimModel, pin.Model]:
    module = load_robot_module(request.param)
    config = SimConfig.load(PEPPER_SIM) if request.param == "pepper" else _panda_config()
    return module, build_model(module, config), pin.buildModelFromUrdf(str(module.urdf_path))


def _configurations(sim: SimModel) -> np.ndarray:
    rng = np.random.default_rng(7)
    return rng.uniform(sim.lower, sim.upper, (N_CONFIGS, len(sim.joint_names)))


def _pin_q(module: RobotModule, sim: SimModel, model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration: controlled joints from ``q``, the others at the module's default."""
    out = pin.neutral(model)
    for jid in range(1, model.njoints):
        name = model.names[jid]
        lo, hi = model.lowerPositionLimit[model.idx_qs[jid]], model.upperPositionLimit[model.idx_qs[jid]]
        value = (
            q[sim.joint_names.index(name)] if name in sim.joint_names else module.default_posture.get(name, 0)
        )
        out[model.idx_qs[jid]] = value if name in sim.joint_names else np.clip(value, lo, hi)
    return out


def _mj_state(sim: SimModel, q: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(sim.model)
    data.qpos[sim.motor_qpos] = q  # gaps stay at 0, velocities at 0
    mujoco.mj_forward(sim.model, data)
    return data


def _world_inertia(
    sim: SimModel, data: mujoco.MjData, bodies: list[int]
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, world COM and world inertia about it of a set of MuJoCo bodies."""
    m = sim.model
    mass = float(sum(m.body_mass[b] for b in bodies))
    com = sum(m.body_mass[b] * data.xipos[b] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        rot = data.ximat[b].reshape(3, 3)
        r = data.xipos[b] - com
        inertia += rot @ np.diag(m.body_inertia[b]) @ rot.T + m.body_mass[b] * (
            r @ r * np.eye(3) - np.outer(r, r)
        )
    return mass, com, inertia


def _bodies_of_joint(sim: SimModel, model: pin.Model, jid: int) -> list[int]:
    """MuJoCo bodies moved rigidly by pinocchio joint ``jid`` (its link and the fixed links on it)."""
    frames = [f for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == jid]
    return [sim.link_bodies[f.name] for f in frames if f.name in sim.link_bodies]


def test_link_poses_agree(robot: tuple[RobotModule, SimModel, pin.Model]) -> None:
    module, sim, model = robot
    pdata = model.createData()
    links = [f for f in model.frames if f.type == pin.FrameType.BODY and f.name in sim.link_bodies]
    assert len(links) == len(sim.link_bodies), "every URDF link is a MuJoCo body"
    for q in _configurations(sim):
        data = _mj_state(sim, q)
        pin.framesForwardKinematics(model, pdata, _pin_q(module, sim, model, q))
        for frame in links:
            body = sim.link_bodies[frame.name]
            placement = pdata.oMf[model.getFrameId(frame.name)]
            np.testing.assert_allclose(data.xpos[body], placement.translation, atol=1e-6, err_msg=frame.name)
            np.testing.assert_allclose(data.xmat[body].reshape(3, 3), placement.rotation, atol=1e-6)


def test_masses_and_inertias_agree(robot: tuple[RobotModule, SimModel, pin.Model]) -> None:
    module, sim, model = robot
    total = pin.computeTotalMass(model) + model.inertias[0].mass  # the universe holds the fixed root links
    assert float(sim.model.body_mass.sum()) == pytest.approx(total, rel=1e-9, abs=1e-9)
    pdata = model.createData()
    for q in _configurations(sim)[:5]:
        data = _mj_state(sim, q)
        pin.forwardKinematics(model, pdata, _pin_q(module, sim, model, q))
        for jid in range(model.njoints):
            expected = pdata.oMi[jid].act(model.inertias[jid])
            if expected.mass == 0:
                continue
            mass, com, inertia = _world_inertia(sim, data, _bodies_of_joint(sim, model, jid))
            assert mass == pytest.approx(expected.mass, rel=1e-9), model.names[jid]
            np.testing.assert_allclose(com, expected.lever, atol=1e-6, err_msg=model.names[jid])
            np.testing.assert_allclose(inertia, expected.inertia, atol=1e-6 * max(1.0, abs(inertia).max()))


def test_gravity_torques_agree(robot: tuple[RobotModule, SimModel, pin.Model]) -> None:
    module, sim, model = robot
    pdata = model.createData()
    v_index = [model.idx_vs[model.getJointId(n)] for n in sim.joint_names]
    for q in _configurations(sim):
        data = _mj_state(sim, q)
        expected = pin.computeGeneralizedGravity(model, pdata, _pin_q(module, sim, model, q))[v_index]
        got = data.qfrc_bias[sim.motor_dof]
        np.testing.assert_allclose(got, expected, atol=1e-6 * max(1.0, abs(expected).max()))
        # The gap hinge carries the same link: the same gravity torque.
        np.testing.assert_allclose(data.qfrc_bias[sim.gap_dof], expected[sim.gap_joints], atol=1e-6 * 10)


def test_pepper_model_structure() -> None:
    module = load_robot_module("pepper")
    sim = build_model(module, SimConfig.load(PEPPER_SIM))
    m = sim.model
    assert sim.joint_names == RobotModel(module).joint_names  # the controller's order
    assert sorted(sim.joint_names) == sorted(module.joints)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.nu == len(sim.joint_names)
    assert len(sim.gap_joints) == len(sim.joint_names)  # every Pepper joint has backlash
    np.testing.assert_allclose(
        m.jnt_range[[m.joint(n + "_backlash").id for n in sim.joint_names], 1] > 0, True
    )
    # The actuator saturates at the URDF effort (stiffness 1): 5.428 N·m at the shoulder pitch.
    assert m.actuator("LShoulderPitch").forcerange[1] == pytest.approx(5.428)
    assert m.dof_frictionloss[sim.motor_dof[sim.joint_names.index("LShoulderPitch")]] == pytest.approx(0.15)


def test_uncontrolled_joints_are_removed() -> None:
    module = load_robot_module("pepper").model_copy(update={"joints": ["LShoulderPitch", "LShoulderRoll"]})
    sim = build_model(module, _pepper_config_without_overrides())
    assert sim.model.nu == 2
    assert sim.model.njnt == 4  # two motors, two gaps


def _pepper_config_without_overrides() -> SimConfig:
    config = SimConfig.load(PEPPER_SIM)
    return config.model_copy(update={"actuators": config.actuators.model_copy(update={"joints": {}})})


def test_override_of_unknown_joint_is_a_config_error() -> None:
    module = load_robot_module("pepper").model_copy(update={"joints": ["LShoulderPitch"]})
    with pytest.raises(ConfigError, match=r"actuators\.joints\.LShoulderRoll: not a controlled joint"):
        build_model(module, SimConfig.load(PEPPER_SIM))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"physics_dt": 0.005}, "Value error, control_dt must be a whole multiple of physics_dt"),
        ({"actuators": {"default": {"kp": 1.0}}}, "actuators.default.kd: Field required"),
        ({"encoder": {"bitz": 12}}, "encoder.bitz: unknown key"),
        ({"latency_cycles": -1}, "latency_cycles: Input should be greater than or equal to 0"),
        (
            {"obstacles": [{"name": "back", "shape": "box", "pos": [0, 0, 0], "size": [1, 2]}]},
            "obstacles[0]: Value error, a box takes 3 size values",
        ),
    ],
)
def test_config_errors(tmp_path: Path, change: dict[str, object], message: str) -> None:
    data = yaml.safe_load(PEPPER_SIM.read_text()) | change
    path = tmp_path / "sim.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        SimConfig.load(path)
    assert str(info.value).startswith(f"{path}: ")
    assert message in str(info.value)


def test_shipped_config_is_complete() -> None:
    """Every key of the schema appears in the shipped YAML (no hidden default)."""
    text = PEPPER_SIM.read_text()
    for key in SimConfig.model_fields:
        if key != "source":
            assert f"{key}:" in text, key


def test_the_simulator_reads_the_controllers_robot_facts(
    robot: tuple[RobotModule, SimModel, pin.Model],
) -> None:
    """Self-collision pairs (panda: `auto` with an SRDF), limits and the default posture come from
    `RobotModel`, so what MuJoCo lets touch is exactly what the controller avoids."""
    module, sim, _ = robot
    controller = RobotModel(module)
    m = sim.model
    touching = {
        frozenset((m.body(m.geom_bodyid[m.pair_geom1[i]]).name, m.body(m.geom_bodyid[m.pair_geom2[i]]).name))
        for i in range(m.npair)
    }
    assert touching == {frozenset(p) for p in controller.collision_link_pairs}
    assert m.npair == len(controller.collision_pairs)  # one MuJoCo pair per pair of geometries
    np.testing.assert_array_equal(sim.lower, controller.limits.lower)
    np.testing.assert_array_equal(sim.upper, controller.limits.upper)
    np.testing.assert_array_equal(sim.default_q, controller.default_q)


def test_the_simulator_refuses_what_the_controller_refuses(tmp_path: Path) -> None:
    """A pair naming a link without collision geometry (Pepper's l_gripper frame) is one error, the
    controller's, from both; a limit override reaches the simulator's clamp."""
    module = load_robot_module("pepper")
    lowered = module.model_copy(update={"limits": {**module.limits, "LElbowRoll": LimitOverride(lower=-1.0)}})
    sim = build_model(lowered, SimConfig.load(PEPPER_SIM))
    assert sim.lower[sim.joint_names.index("LElbowRoll")] == -1.0
    bad = module.model_copy(
        update={"self_collision": SelfCollision(pairs=[CollisionPair(body1="l_gripper", body2="Head")])}
    )
    with pytest.raises(ConfigError) as from_controller:
        RobotModel(bad).collision_pairs  # noqa: B018
    with pytest.raises(ConfigError) as from_simulator:
        build_model(bad, SimConfig.load(PEPPER_SIM))
    assert str(from_simulator.value) == str(from_controller.value)
    assert "self_collision.pairs[0].body1: link 'l_gripper' has no collision geometry" in str(
        from_simulator.value
    )
