"""Build the simulated robot's ``mujoco.MjModel`` from the robot module's URDF (one source of truth).

The URDF is cleaned of what MuJoCo cannot read (visuals, ``package://`` URIs, ``.dae`` meshes) and
parsed into an ``MjSpec``; the actuation is added in code. Per controlled joint::

    position actuator ──τ──▶ motor hinge ──(gap hinge, |gap| ≤ b)──▶ link
      (integrator:          armature,         backlash: the link turns
       reference ramps      viscous,          freely over ±b around the
       once per cycle)      Coulomb, stop     motor, then drives against it

Both hinges sit on the link's body, coincident: the link angle is motor + gap, the rotor inertia
(armature) lives on the motor coordinate only, and the friction acts on the motor velocity. Joints
that are not controlled are removed and their body is fixed at the default posture.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from taskqp.errors import ConfigError
from taskqp.robot.model import RobotModel
from taskqp.robot.module import RobotModule
from taskqp.sim.config import Actuator, SimConfig

GAP_SUFFIX = "_backlash"
_MESH_FORMATS = (".stl", ".obj", ".msh")
_ROBOT, _SCENE = 2, 1  # contype/conaffinity bits
_LOCKABLE = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)


@dataclass(frozen=True)
class SimModel:
    """The compiled model and where each controlled joint's pieces live in it."""

    model: mujoco.MjModel
    joint_names: list[str]  # controlled, in the controller's (pinocchio's) order
    lower: np.ndarray  # rad, joint limits used to clamp commands (module overrides applied)
    upper: np.ndarray
    effort: np.ndarray  # N·m, torque saturation (stiffness × effort limit)
    default_q: np.ndarray  # rad, the module's default posture (RobotModel.default_q)
    motor_qpos: np.ndarray  # qpos address of each motor hinge
    motor_dof: np.ndarray  # dof address of each motor hinge
    gap_joints: np.ndarray  # indices into joint_names of the joints that have a gap hinge
    gap_qpos: np.ndarray  # qpos address of those gap hinges
    gap_dof: np.ndarray
    actuator_act: np.ndarray  # act address of each joint's actuator (actuator id = joint index)
    link_bodies: dict[str, int]  # URDF link name -> body id (the world excluded)

    def link_q(self, qpos: np.ndarray) -> np.ndarray:
        """rad, link angles (motor + gap)."""
        q = qpos[self.motor_qpos]  # indexing with an array copies
        q[self.gap_joints] += qpos[self.gap_qpos]
        return q

    def link_qdot(self, qvel: np.ndarray) -> np.ndarray:
        """rad/s, link velocities."""
        v = qvel[self.motor_dof]
        v[self.gap_joints] += qvel[self.gap_dof]
        return v


def build_model(module: RobotModule, config: SimConfig) -> SimModel:
    """The MuJoCo model of ``module`` actuated as ``config`` says."""
    spec = _spec_from_urdf(module)
    spec.option.timestep = config.physics_dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960

    robot = RobotModel(module)  # joints, limits, locked posture and pairs: the controller's facts
    urdf_joints = {j.name: j for j in spec.joints if j.type in _LOCKABLE}
    controlled = robot.joint_names
    missing = [n for n in controlled if n not in urdf_joints]
    if missing:
        raise ConfigError(
            f"not movable joints of the URDF in MuJoCo: {missing}", file=module.source_name, loc=("joints",)
        )
    config.check_joints(controlled)
    locked = robot.locked_posture
    for equality in list(spec.equalities):  # URDF mimic joints; a locked joint has nothing to couple
        if {equality.name1, equality.name2} & set(locked):
            spec.delete(equality)
    for name, value in locked.items():
        if name in urdf_joints:
            _lock(spec, urdf_joints[name], value)

    limits = robot.limits
    effort = []
    for i, name in enumerate(controlled):
        joint = urdf_joints[name]
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            raise ConfigError(
                "the simulator drives revolute joints only", file=module.source_name, loc=("joints",)
            )
        if not np.isfinite(limits.effort[i]):
            raise ConfigError(
                f"{name}: a controlled joint needs an effort limit", file=module.source_name, loc=("limits",)
            )
        act = config.actuators.for_joint(name)
        effort.append(act.stiffness * limits.effort[i])
        _add_motor(spec, joint, act, config, limits.lower[i], limits.upper[i], effort[-1])

    _add_scene(spec, config)
    _set_contacts(spec, robot.collision_link_pairs)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ConfigError(f"MuJoCo cannot compile the model: {exc}", file=str(module.urdf_path)) from None

    motor_jnt = [model.joint(n).id for n in controlled]
    gap_joints = [i for i, n in enumerate(controlled) if config.actuators.for_joint(n).backlash > 0]
    gap_jnt = [model.joint(controlled[i] + GAP_SUFFIX).id for i in gap_joints]
    return SimModel(
        model=model,
        joint_names=controlled,
        lower=limits.lower.copy(),
        upper=limits.upper.copy(),
        effort=np.array(effort),
        default_q=robot.default_q.copy(),
        motor_qpos=model.jnt_qposadr[motor_jnt].copy(),
        motor_dof=model.jnt_dofadr[motor_jnt].copy(),
        gap_joints=np.array(gap_joints, dtype=int),
        gap_qpos=model.jnt_qposadr[gap_jnt].copy(),
        gap_dof=model.jnt_dofadr[gap_jnt].copy(),
        actuator_act=np.array([model.actuator_actadr[model.actuator(n).id] for n in controlled]),
        link_bodies={model.body(i).name: i for i in range(1, model.nbody)},
    )


def _spec_from_urdf(module: RobotModule) -> mujoco.MjSpec:
    urdf = module.urdf_path
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        raise ConfigError(f"invalid URDF: {exc}", file=str(urdf)) from None
    for link in root.iter("link"):
        for element in [*link.findall("visual"), *link.findall("collision")]:
            mesh = element.find("geometry/mesh")
            if mesh is None:
                continue
            path = _resolve_mesh(mesh.get("filename", ""), urdf.parent, module.package_paths)
            if path is None or path.suffix.lower() not in _MESH_FORMATS:
                link.remove(element)  # e.g. .dae visuals: MuJoCo cannot read them
            else:
                mesh.set("filename", str(path))
    extension = root.find("mujoco")
    if extension is None:
        extension = ET.SubElement(root, "mujoco")
    compiler = extension.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(extension, "compiler")
    # Keep every URDF link as a body: links are what forces and truth are reported on.
    compiler.set("fusestatic", "false")
    compiler.set("strippath", "false")
    compiler.set("discardvisual", "true")  # collision shapes are drawn instead; visuals only cost time
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as exc:
        raise ConfigError(f"MuJoCo cannot read the URDF: {exc}", file=str(urdf)) from None


def _resolve_mesh(uri: str, base: Path, package_paths: list[Path]) -> Path | None:
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        for directory in package_paths:
            if (directory / rest).exists():
                return directory / rest
        return None
    path = Path(uri.removeprefix("file://"))
    path = path if path.is_absolute() else base / path
    return path if path.exists() else None


def _lock(spec: mujoco.MjSpec, joint: mujoco.MjsJoint, value: float) -> None:
    """Remove ``joint`` and bake ``value`` into its body's pose (exact, and no solver work)."""
    body = joint.parent
    rot = np.eye(3)
    mujoco.mju_quat2Mat(rot.reshape(-1), np.asarray(body.quat, dtype=float))
    axis = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
    pivot = np.asarray(joint.pos, dtype=float)
    if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = np.asarray(body.pos) + rot @ (axis * value)
    else:
        turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, axis, value)
        turn_mat = np.zeros(9)
        mujoco.mju_quat2Mat(turn_mat, turn)
        body.pos = np.asarray(body.pos) + rot @ (pivot - turn_mat.reshape(3, 3) @ pivot)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, np.asarray(body.quat, dtype=float), turn)
        body.quat = quat
    spec.delete(joint)


def _add_motor(
    spec: mujoco.MjSpec,
    joint: mujoco.MjsJoint,
    act: Actuator,
    config: SimConfig,
    lower: float,
    upper: float,
    torque: float,
) -> None:
    c = config.constraints
    # The URDF hinge becomes the motor: rotor inertia, friction, and the hard stop past the limit.
    joint.armature = act.armature
    joint.damping = (act.viscous, 0.0, 0.0)  # linear term only (MuJoCo 4 adds polynomial terms)
    joint.frictionloss = act.coulomb
    joint.solref_friction = c.friction_solref
    joint.solimp_friction = c.friction_solimp
    joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    joint.range = (lower - c.stop_margin, upper + c.stop_margin)
    joint.solref_limit = c.stop_solref
    joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # saturation is on the actuator
    if act.backlash > 0:
        gap = joint.parent.add_joint(
            name=joint.name + GAP_SUFFIX, type=mujoco.mjtJoint.mjJNT_HINGE, pos=joint.pos, axis=joint.axis
        )
        gap.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        gap.range = (-act.backlash, act.backlash)
        gap.solref_limit = c.backlash_solref
    # τ = kp·(act − q_motor) − kd·q̇_motor with act integrating ctrl (the reference rate): a ramp
    # inside MuJoCo, set once per cycle. SimRobot offsets act by (kd/kp)·rate so that the D term acts
    # on the velocity error.
    gain = np.zeros(10)
    gain[0] = act.kp
    bias = np.zeros(10)
    bias[1] = -act.kp
    bias[2] = -act.kd
    spec.add_actuator(
        name=joint.name,
        target=joint.name,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        dyntype=mujoco.mjtDyn.mjDYN_INTEGRATOR,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        gainprm=gain,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        biasprm=bias,
        actearly=True,  # the force of step k uses the reference at the end of step k
        forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        forcerange=(-torque, torque),
    )


def _add_scene(spec: mujoco.MjSpec, config: SimConfig) -> None:
    world = spec.worldbody
    world.add_light(name="sun", pos=(0.0, 0.0, 3.0), dir=(0.0, 0.0, -1.0), diffuse=(0.7, 0.7, 0.7))
    if config.floor:
        spec.add_texture(
            name="grid",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            rgb1=(0.35, 0.4, 0.45),
            rgb2=(0.25, 0.3, 0.35),
            width=256,
            height=256,
        )
        floor_mat = spec.add_material(name="floor", texrepeat=(8.0, 8.0), reflectance=0.1)
        floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
        world.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=(4.0, 4.0, 0.05), material="floor"
        )
    shapes = {
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
        "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    }
    for obstacle in config.obstacles:
        size = np.zeros(3)
        size[: len(obstacle.size)] = obstacle.size
        world.add_geom(
            name=obstacle.name,
            type=shapes[obstacle.shape],
            pos=obstacle.pos,
            quat=_rpy_quat(obstacle.rpy),
            size=size,
            rgba=obstacle.rgba,
        )


def _set_contacts(spec: mujoco.MjSpec, pairs: list[tuple[str, str]]) -> None:
    """Robot geoms touch the scene (floor, obstacles) through contype/conaffinity bits, and each other
    only in the module's self-collision pairs (``RobotModel.collision_link_pairs``, the ones the
    controller avoids): primitive shapes overlap at most joints."""
    robot_geoms: dict[str, list[str]] = {}
    for geom in spec.geoms:
        if geom.contype == 0 and geom.conaffinity == 0:
            continue  # visual
        body = geom.parent
        if body.name == "world":
            geom.contype, geom.conaffinity = _SCENE, _ROBOT
            continue
        names = robot_geoms.setdefault(body.name, [])
        if not geom.name:
            geom.name = f"{body.name}/collision{len(names)}"
        names.append(geom.name)
        geom.contype, geom.conaffinity = _ROBOT, _SCENE
    for body1, body2 in pairs:
        for g1 in robot_geoms.get(body1, []):
            for g2 in robot_geoms.get(body2, []):
                spec.add_pair(geomname1=g1, geomname2=g2)


def _rpy_quat(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(yaw)·Ry(pitch)·Rx(roll)) as a MuJoCo quaternion (w, x, y, z)."""
    r, p, y = (a / 2 for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
