"""Pepper's model against the fact sheet (../shared/reference/pepper-model-facts.md).

The numbers below are typed from the fact sheet (tables 2 and 3, sections 4 and 5); they are the reference,
not the URDF. A torso-rooted model is built here from those tables, as the ROS URDF is, to check the
re-rooting of the leg chain.
"""

from __future__ import annotations

import importlib.util
import itertools
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin
import pytest

from taskqp.robot.module import RobotModule, load_robot_module

# --- Table 2: joints of the ROS URDF (torso-rooted). Hands and wheels are fixed in our model. ----------
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class J:
    name: str
    parent: str
    child: str
    xyz: Vec3
    axis: str | None = None  # "x", "y", "z"; None: fixed
    lower: float = 0.0
    upper: float = 0.0
    velocity: float = 0.0
    effort: float = 0.0
    rpy: Vec3 = (0.0, 0.0, 0.0)


EP = -0.157079  # elbow frame pitch
BIG = (-2.08567, 2.08567, 7.33998, 5.428)  # lower, upper, velocity, effort: HeadYaw, ShoulderPitch, ElbowYaw
ROLL_POS = (0.00872665, 1.56207, 9.22756, 2.666)  # LShoulderRoll, RElbowRoll
ROLL_NEG = (-1.56207, -0.00872665, 9.22756, 2.666)  # RShoulderRoll, LElbowRoll
WRIST = (-1.82387, 1.82387, 17.3835, 0.2014)
ROS_JOINTS = [
    J("HeadYaw", "torso", "Neck", (-0.038, 0, 0.1699), "z", *BIG),
    J("HeadPitch", "Neck", "Head", (0, 0, 0), "y", -0.706858, 0.637045, 9.22756, 2.666),
    J("HipRoll", "torso", "Hip", (2e-05, 0, -0.139), "x", -0.514872, 0.514872, 2.27032, 10.1884),
    J("HipPitch", "Hip", "Pelvis", (0, 0, -0.079), "y", -1.03847, 1.03847, 2.93276, 19.787),
    J("KneePitch", "Pelvis", "Tibia", (0, 0, -0.268), "y", -0.514872, 0.514872, 2.93276, 27.702),
    J("base_footprint_joint", "Tibia", "base_footprint", (0, 0, -0.334)),
    J("WheelFL", "Tibia", "WheelFL_link", (0.09, 0.155, -0.264), rpy=(0, 0, 1.07517)),
    J("WheelFR", "Tibia", "WheelFR_link", (0.09, -0.155, -0.264), rpy=(0, 0, -1.07517)),
    J("WheelB", "Tibia", "WheelB_link", (-0.17, 0, -0.264), rpy=(0, 0, -3.14159)),
    J("LShoulderPitch", "torso", "LShoulder", (-0.057, 0.14974, 0.08682), "y", *BIG),
    J("LShoulderRoll", "LShoulder", "LBicep", (0, 0, 0), "z", *ROLL_POS),
    J("LElbowYaw", "LBicep", "LElbow", (0.1812, 0.015, 0.00013), "x", *BIG, rpy=(0, EP, 0)),
    J("LElbowRoll", "LElbow", "LForeArm", (0, 0, 0), "z", *ROLL_NEG),
    J("LWristYaw", "LForeArm", "l_wrist", (0.15, 0, 0), "x", *WRIST),
    J("LHand", "l_wrist", "l_gripper", (0.025, 0, 0)),
    J("RShoulderPitch", "torso", "RShoulder", (-0.057, -0.14974, 0.08682), "y", *BIG),
    J("RShoulderRoll", "RShoulder", "RBicep", (0, 0, 0), "z", *ROLL_NEG),
    J("RElbowYaw", "RBicep", "RElbow", (0.1812, -0.015, 0.00013), "x", *BIG, rpy=(0, EP, 0)),
    J("RElbowRoll", "RElbow", "RForeArm", (0, 0, 0), "z", *ROLL_POS),
    J("RWristYaw", "RForeArm", "r_wrist", (0.15, 0, 0), "x", *WRIST),
    J("RHand", "r_wrist", "r_gripper", (0.025, 0, 0)),
]
ACTUATED = [j.name for j in ROS_JOINTS if j.axis is not None]

# --- Table 3: mass, COM (link frame), ixx iyy izz ixy ixz iyz about the COM -----------------------------
WHEEL = (1.58028, (0, 0, 0), (0.00299756, 0.00303229, 0.00296585, 6.3068e-07, 5.56903e-06, -9.0408e-07))
HAND = (2e-06, (0, 0, 0), (1.1e-09, 1.1e-09, 1.1e-09, 0, 0, 0))
INERTIALS: dict[str, tuple[float, tuple[float, ...], tuple[float, ...]]] = {
    "torso": (
        3.99533,
        (0.00322, 0, -0.01029),
        (0.0452761, 0.0432702, 0.0258881, 0, 0.00499091, -0.000266886),
    ),
    "Neck": (
        0.27391,
        (-0.00207, 0, -0.02636),
        (0.000343501, 0.000493898, 0.000215252, 0, -1.88563e-05, 2.09863e-06),
    ),
    "Head": (1.51893, (0.00312, 0, 0.11152), (0.00597209, 0.0059054, 0.00570374, 0, 0.000125138, 4.3428e-07)),
    "Hip": (
        1.02338,
        (0.00032, 0, -0.06039),
        (0.00502422, 0.00640971, 0.00441082, 0, -2.54911e-05, 0.000159449),
    ),
    "Pelvis": (
        2.45917,
        (0.00237, 0, -0.09654),
        (0.034351, 0.0303122, 0.0143771, 0, 0.000223034, -8.37542e-05),
    ),
    "Tibia": (
        11.6015,
        (0.00220451, 0, -0.185729),
        (0.129229, 0.122839, 0.108168, -0.000401943, 0.00048556, -1.01666e-08),
    ),
    "LShoulder": (
        0.3125,
        (0.00018, -0.01856, 0.00099),
        (0.000361198, 0.000137229, 0.000399194, -1.98347e-06, 6.35907e-07, -5.68878e-06),
    ),
    "LBicep": (
        0.50527,
        (0.08151, 0.01284, -0.01017),
        (0.000500872, 0.00126284, 0.00115718, -3.55918e-05, 8.51263e-05, 9.06813e-06),
    ),
    "LElbow": (
        0.27495,
        (-0.02297, -0.00019, 0.00119),
        (0.000122971, 0.000331766, 0.000303047, 9.86024e-07, -2.55838e-05, -1.98925e-06),
    ),
    "LForeArm": (
        0.16579,
        (0.0593, 0.00271, -0.01014),
        (0.00156513, 0.00173219, 0.000273081, 1.47517e-05, -6.05746e-05, -1.7619e-07),
    ),
    "l_wrist": (
        0.27555,
        (0.03536, -0.00072, -0.00207),
        (0.000151643, 0.000431099, 0.000456172, 1.06629e-05, 2.89509e-06, -3.13715e-06),
    ),
    "RShoulder": (
        0.3125,
        (0.00018, 0.01856, 0.00099),
        (0.000361198, 0.000137229, 0.000399194, 1.98347e-06, 6.35907e-07, 5.68878e-06),
    ),
    "RBicep": (
        0.50527,
        (0.08151, -0.01284, -0.01017),
        (0.000500872, 0.00126284, 0.00115718, 3.55918e-05, 8.51263e-05, -9.06813e-06),
    ),
    "RElbow": (
        0.27495,
        (-0.02297, 0.00019, 0.00119),
        (0.000122971, 0.000331766, 0.000303047, -9.86024e-07, -2.55838e-05, 1.98925e-06),
    ),
    "RForeArm": (
        0.16579,
        (0.0593, -0.00271, -0.01014),
        (0.00156513, 0.00173219, 0.000273081, -1.47517e-05, -6.05746e-05, 1.7619e-07),
    ),
    "r_wrist": (
        0.27555,
        (0.03536, 0.00072, -0.00207),
        (0.000151643, 0.000431099, 0.000456172, -1.06629e-05, 2.89509e-06, 3.13715e-06),
    ),
    "WheelFL_link": WHEEL,
    "WheelFR_link": WHEEL,
    "WheelB_link": WHEEL,
    "l_gripper": HAND,
    "r_gripper": HAND,
}

# --- Sections 4 and 5: derived quantities at q = 0, world frame at base_footprint ----------------------
FRAME_POSITIONS = {  # a link frame sits at its parent joint
    "LShoulder": (-0.05702, 0.14974, 0.90682),  # LShoulderPitch axis location
    "LElbow": (0.12418, 0.16474, 0.90695),  # LElbowYaw / LElbowRoll frame
    "LForeArm": (0.12418, 0.16474, 0.90695),
    "l_wrist": (0.27233, 0.16474, 0.93042),
    "Neck": (-0.03802, 0.0, 0.98990),
    "RShoulder": (-0.05702, -0.14974, 0.90682),
    "RElbow": (0.12418, -0.16474, 0.90695),
    "RForeArm": (0.12418, -0.16474, 0.90695),
    "r_wrist": (0.27233, -0.16474, 0.93042),
}
COM_HEIGHTS = {"Tibia": 0.148, "Pelvis": 0.506, "Hip": 0.621, "torso": 0.810}  # section 4, to the mm
TOTAL_MASS = 28.68
DISTAL_MASS = {"LShoulderPitch": 1.534, "LShoulderRoll": 1.222, "LElbowYaw": 0.716, "LElbowRoll": 0.441}
DISTAL_MASS["LWristYaw"] = 0.276
SHOULDER_GRAVITY_TORQUE = 2.21  # N·m, arm horizontal
AXIS_INERTIA = {  # kg·m², printed to 4 decimals
    "LShoulderPitch": 0.0607,
    "LShoulderRoll": 0.0590,
    "LElbowYaw": 0.0019,
    "LElbowRoll": 0.0108,
    "LWristYaw": 0.0002,
    "HeadPitch": 0.0248,
    "HeadYaw": 0.0059,
}
# Where the floor-rooted model moves a link frame (to the joint of the reversed chain), in the ROS frame.
REROOT_SHIFT = {"Pelvis": (0, 0, -0.268), "Hip": (0, 0, -0.079), "torso": (2e-05, 0, -0.139)}

ARM_PAIR_LINKS = ("LBicep", "LForeArm", "l_wrist", "RBicep", "RForeArm", "r_wrist")
REQUIRED_PAIRS = {
    *((a, b) for a in ARM_PAIR_LINKS for b in ("Head", "torso", "Pelvis")),
    ("l_wrist", "r_wrist"),
    ("LForeArm", "r_wrist"),
    ("RForeArm", "l_wrist"),
    ("LForeArm", "RForeArm"),
}
LINKS_WITH_COLLISION = [
    *("LShoulder", "LBicep", "LElbow", "LForeArm", "l_wrist"),
    *("RShoulder", "RBicep", "RElbow", "RForeArm", "r_wrist"),
    *("Neck", "Head", "torso", "Hip", "Pelvis", "Tibia"),
]


# --- Fixtures ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def module() -> RobotModule:
    return load_robot_module("pepper")


@pytest.fixture(scope="module")
def urdf(module: RobotModule) -> Path:
    return module.urdf_path


@pytest.fixture(scope="module")
def model(urdf: Path) -> pin.Model:
    return pin.buildModelFromUrdf(str(urdf))


def q_of(model: pin.Model, values: dict[str, float]) -> np.ndarray:
    q = pin.neutral(model)
    for name, value in values.items():
        q[model.idx_qs[model.getJointId(name)]] = value
    return q


def frame_placements(model: pin.Model, q: np.ndarray) -> dict[str, pin.SE3]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {f.name: data.oMf[i] for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}


def joint_of_link(model: pin.Model, link: str) -> int:
    return model.frames[model.getFrameId(link, pin.FrameType.BODY)].parentJoint


# --- A torso-rooted reference model, built from the tables as the ROS URDF is -----------------------
def build_reference() -> pin.Model:
    axes = {"x": pin.JointModelRX, "y": pin.JointModelRY, "z": pin.JointModelRZ}
    ref = pin.Model()
    where: dict[str, tuple[int, pin.SE3]] = {"torso": (0, pin.SE3.Identity())}  # link -> joint, placement
    frame_ids = {"torso": ref.addBodyFrame("torso", 0, pin.SE3.Identity(), 0)}

    def inertia(link: str) -> pin.Inertia:
        mass, com, (ixx, iyy, izz, ixy, ixz, iyz) = INERTIALS[link]
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        return pin.Inertia(mass, np.array(com, dtype=float), tensor)

    ref.appendBodyToJoint(0, inertia("torso"), pin.SE3.Identity())
    pending = list(ROS_JOINTS)
    while pending:
        j = next(j for j in pending if j.parent in where)
        pending.remove(j)
        parent_joint, parent_placement = where[j.parent]
        origin = pin.SE3(pin.rpy.rpyToMatrix(*j.rpy), np.array(j.xyz, dtype=float))
        placement = parent_placement * origin
        if j.axis is None:
            where[j.child] = (parent_joint, placement)
        else:
            joint_id = ref.addJoint(
                parent_joint,
                axes[j.axis](),
                placement,
                j.name,
                np.array([j.effort]),
                np.array([j.velocity]),
                np.array([j.lower]),
                np.array([j.upper]),
            )
            where[j.child] = (joint_id, pin.SE3.Identity())
        joint_id, link_placement = where[j.child]
        if j.child in INERTIALS:
            ref.appendBodyToJoint(joint_id, inertia(j.child), link_placement)
        frame_ids[j.child] = ref.addBodyFrame(j.child, joint_id, link_placement, frame_ids[j.parent])
    return ref


@pytest.fixture(scope="module")
def reference() -> pin.Model:
    return build_reference()


def random_configurations(model: pin.Model, count: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    return [pin.neutral(model), *(rng.uniform(lo, hi) for _ in range(count))]


def to_reference_q(model: pin.Model, reference: pin.Model, q: np.ndarray) -> np.ndarray:
    names = [model.names[i] for i in range(1, model.njoints)]
    return q_of(reference, {n: q[model.idx_qs[model.getJointId(n)]] for n in names})


# --- Tests ---------------------------------------------------------------------------------------------
def test_module_validates(module: RobotModule, model: pin.Model) -> None:
    assert module.name == "pepper"
    assert module.joints == [
        *("HeadYaw", "HeadPitch", "HipRoll", "HipPitch", "KneePitch"),
        *("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw"),
        *("RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw"),
    ]
    for frame in module.frames:
        assert model.existFrame(frame), frame
    for name, value in module.default_posture.items():
        joint = model.joints[model.getJointId(name)]
        assert model.lowerPositionLimit[joint.idx_q] <= value <= model.upperPositionLimit[joint.idx_q], name


def test_joints_are_the_15_actuated_ones(model: pin.Model) -> None:
    assert model.nq == model.nv == 15
    assert sorted(model.names[1:]) == sorted(ACTUATED)
    assert model.frames[0].name == "universe"
    assert model.existFrame("base_footprint") and joint_of_link(model, "base_footprint") == 0


@pytest.mark.parametrize("j", [j for j in ROS_JOINTS if j.axis is not None], ids=lambda j: j.name)
def test_limits(model: pin.Model, j: J) -> None:
    joint = model.joints[model.getJointId(j.name)]
    assert model.lowerPositionLimit[joint.idx_q] == pytest.approx(j.lower, rel=1e-12)
    assert model.upperPositionLimit[joint.idx_q] == pytest.approx(j.upper, rel=1e-12)
    assert model.velocityLimit[joint.idx_v] == pytest.approx(j.velocity, rel=1e-12)
    assert model.effortLimit[joint.idx_v] == pytest.approx(j.effort, rel=1e-12)


@pytest.mark.parametrize("link", FRAME_POSITIONS)
def test_frame_positions_at_zero(model: pin.Model, link: str) -> None:
    placement = frame_placements(model, pin.neutral(model))[link]
    np.testing.assert_allclose(placement.translation, FRAME_POSITIONS[link], atol=1e-3)


def test_world_frame_is_the_floor(model: pin.Model) -> None:
    placements = frame_placements(model, pin.neutral(model))
    assert placements["base_footprint"].isIdentity()
    assert placements["Tibia"].translation[2] == pytest.approx(0.334, abs=1e-12)


@pytest.mark.parametrize("link", COM_HEIGHTS)
def test_leg_com_heights_at_zero(model: pin.Model, link: str) -> None:
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    joint_id = joint_of_link(model, link)
    com = data.oMi[joint_id].act(model.inertias[joint_id].lever)
    if joint_id == 0:  # Tibia is merged with the wheels (COMs at z = 0.07) into the universe: undo that
        wheels = 3 * WHEEL[0] * np.array([0, 0, 0.334 - 0.264])
        com = (com * model.inertias[0].mass - wheels) / INERTIALS["Tibia"][0]
    assert com[2] == pytest.approx(COM_HEIGHTS[link], abs=1e-3)


def test_total_mass(model: pin.Model) -> None:
    # pin.computeTotalMass leaves out the universe, which holds Tibia and the wheels (fixed to the floor).
    total = sum(inertia.mass for inertia in model.inertias)
    assert total == pytest.approx(TOTAL_MASS, abs=0.02)


def test_link_masses_in_urdf(urdf: Path) -> None:
    masses: dict[str, float] = {}
    for element in ET.parse(urdf).getroot().iter("link"):
        mass_element = element.find("inertial/mass")
        if mass_element is not None:
            masses[str(element.get("name"))] = float(str(mass_element.get("value")))
    assert set(masses) == set(INERTIALS)
    for link, (mass, _, _) in INERTIALS.items():
        assert masses[link] == pytest.approx(mass, abs=1e-6), link


def test_link_masses_in_pinocchio(model: pin.Model) -> None:
    """Pinocchio merges the links on fixed joints into their parent joint's body: compare the sums."""
    groups: dict[int, list[str]] = {}
    for link in INERTIALS:
        groups.setdefault(joint_of_link(model, link), []).append(link)
    assert sorted(groups[0]) == sorted(["Tibia", "WheelFL_link", "WheelFR_link", "WheelB_link"])
    assert sorted(groups[model.getJointId("LWristYaw")]) == ["l_gripper", "l_wrist"]
    assert len(groups) == model.njoints
    for joint_id, links in groups.items():
        expected = sum(INERTIALS[link][0] for link in links)
        assert model.inertias[joint_id].mass == pytest.approx(expected, abs=1e-6), links


@pytest.mark.parametrize("joint", DISTAL_MASS)
def test_distal_mass(model: pin.Model, joint: str) -> None:
    subtree = model.subtrees[model.getJointId(joint)]
    assert sum(model.inertias[i].mass for i in subtree) == pytest.approx(DISTAL_MASS[joint], abs=0.002)


@pytest.mark.parametrize("side", ["L", "R"])
def test_shoulder_gravity_torque(model: pin.Model, side: str) -> None:
    data = model.createData()
    g = pin.computeGeneralizedGravity(model, data, pin.neutral(model))
    torque = g[model.joints[model.getJointId(f"{side}ShoulderPitch")].idx_v]
    # g is the torque that holds the arm; gravity pulls towards positive pitch (arm down): it is negative.
    assert torque == pytest.approx(-SHOULDER_GRAVITY_TORQUE, abs=0.02)


@pytest.mark.parametrize("joint", AXIS_INERTIA)
def test_inertia_about_axis(model: pin.Model, reference: pin.Model, joint: str) -> None:
    """Diagonal of the joint-space inertia at q = 0: the inertia of the distal links about the axis."""

    def axis_inertia(m: pin.Model) -> float:
        matrix = pin.crba(m, m.createData(), pin.neutral(m))
        v = m.joints[m.getJointId(joint)].idx_v
        return float(matrix[v, v])

    value, expected = axis_inertia(model), axis_inertia(reference)
    assert value == pytest.approx(expected, rel=0.02)  # the reference model, from tables 2 and 3
    printed = AXIS_INERTIA[joint]
    assert abs(value - printed) <= 0.5e-4  # section 5, to its printed precision
    if printed >= 0.0025:  # where 2 % is coarser than the 4 printed decimals (not ElbowYaw 0.0019, WristYaw)
        assert value == pytest.approx(printed, rel=0.02)


def test_matches_torso_rooted_reference(model: pin.Model, reference: pin.Model) -> None:
    """At random q: every link's pose (relative to the floor) and spatial inertia equal the ROS model's."""
    shifts = {k: pin.SE3(np.eye(3), np.array(v, dtype=float)) for k, v in REROOT_SHIFT.items()}
    for q in random_configurations(model, 20):
        ours = frame_placements(model, q)
        theirs = frame_placements(reference, to_reference_q(model, reference, q))
        floor_inv = theirs["base_footprint"].inverse()
        for link, placement in ours.items():
            expected = floor_inv * theirs[link] * shifts.get(link, pin.SE3.Identity())
            np.testing.assert_allclose(placement.homogeneous, expected.homogeneous, atol=1e-9, err_msg=link)
        # Arm links relative to the torso: as in the ROS model, up to the torso frame's own shift.
        torso_ros = theirs["torso"] * shifts["torso"]
        for link in ("LBicep", "LForeArm", "l_wrist", "r_gripper", "Head"):
            relative = ours["torso"].inverse() * ours[link]
            expected = torso_ros.inverse() * theirs[link]
            np.testing.assert_allclose(relative.homogeneous, expected.homogeneous, atol=1e-9, err_msg=link)

        # Spatial inertias in the floor frame, link by link (merged groups where pinocchio merges).
        def world_inertias(m: pin.Model, qq: np.ndarray, floor: pin.SE3) -> dict[frozenset[str], np.ndarray]:
            data = m.createData()
            pin.forwardKinematics(m, data, qq)
            out: dict[frozenset[str], np.ndarray] = {}
            for i in range(m.njoints):
                links = frozenset(
                    f.name
                    for f in m.frames
                    if f.type == pin.FrameType.BODY and f.parentJoint == i and f.name in INERTIALS
                )
                out[links] = (floor * data.oMi[i]).act(m.inertias[i]).matrix()
            return out

        mine = world_inertias(model, q, pin.SE3.Identity())
        ref = world_inertias(reference, to_reference_q(model, reference, q), floor_inv)
        assert set(mine) == set(ref)
        for links, matrix in mine.items():
            np.testing.assert_allclose(matrix, ref[links], atol=1e-9, err_msg=str(sorted(links)))


# --- Self-collision ------------------------------------------------------------------------------------
def pair_distances(model: pin.Model, urdf: Path, module: RobotModule, q: np.ndarray) -> dict[tuple, float]:
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
    by_link: dict[str, list[int]] = {}
    for i, g in enumerate(geom.geometryObjects):
        by_link.setdefault(model.frames[g.parentFrame].name, []).append(i)
    index: list[tuple[str, str]] = []
    for p in module.self_collision.pairs:
        for a, b in itertools.product(by_link[p.body1], by_link[p.body2]):
            geom.addCollisionPair(pin.CollisionPair(a, b))
            index.append((p.body1, p.body2))
    data, geom_data = model.createData(), pin.GeometryData(geom)
    pin.computeDistances(model, data, geom, geom_data, q)
    distances: dict[tuple, float] = {}
    for k, key in enumerate(index):
        d = geom_data.distanceResults[k].min_distance
        distances[key] = min(d, distances.get(key, np.inf))
    return distances


def test_collision_geometry_present(model: pin.Model, urdf: Path) -> None:
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
    links = {model.frames[g.parentFrame].name for g in geom.geometryObjects}
    assert set(LINKS_WITH_COLLISION) <= links


def test_self_collision_pairs_present(module: RobotModule) -> None:
    sc = module.self_collision
    assert sc.mode == "pairs"
    pairs = {(p.body1, p.body2) for p in sc.pairs}
    assert len(pairs) == len(sc.pairs) >= 12
    assert pairs >= REQUIRED_PAIRS
    for p in sc.pairs:
        assert p.interaction_distance == 0.03 and p.safety_distance == 0.01


@pytest.mark.parametrize("posture", ["default", "zero", "zero_clamped"])
def test_self_collision_pairs_apart(model: pin.Model, urdf: Path, module: RobotModule, posture: str) -> None:
    if posture == "default":
        q = q_of(model, module.default_posture)
    else:
        q = pin.neutral(model)  # arms forward; ShoulderRoll = 0 is 0.5° outside its limits
        if posture == "zero_clamped":
            q = np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)
    distances = pair_distances(model, urdf, module, q)
    safety = {(p.body1, p.body2): p.safety_distance for p in module.self_collision.pairs}
    assert set(distances) == set(safety)
    for pair, distance in distances.items():
        assert distance > safety[pair], (pair, distance)


# --- MuJoCo and the generator ------------------------------------------------------------------------
def test_mujoco_loads(model: pin.Model, urdf: Path) -> None:
    import mujoco

    mj = mujoco.MjModel.from_xml_path(str(urdf))
    names = {mj.joint(i).name for i in range(mj.njnt)}
    assert names == set(ACTUATED)
    for link in ("l_gripper", "r_gripper", "base_footprint", "WheelB_link"):
        assert mj.body(link).name == link  # fixed links are kept (fusestatic="false")
    assert mj.body_mass.sum() == pytest.approx(sum(i.mass for i in model.inertias), abs=1e-9)
    colliding = (mj.geom_contype != 0) | (mj.geom_conaffinity != 0)
    assert colliding.sum() == len(LINKS_WITH_COLLISION)  # the visuals do not collide


def load_generator(urdf: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location("pepper_make_urdf", urdf.with_name("make_urdf.py"))
    assert spec is not None and spec.loader is not None
    generator = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = generator  # dataclasses look their module up
    try:
        spec.loader.exec_module(generator)
    finally:
        del sys.modules[spec.name]
    return generator


def test_urdf_is_in_sync_with_its_generator(urdf: Path) -> None:
    generator = load_generator(urdf)
    assert urdf.read_text() == generator.urdf_text(generator.build()), "run make_urdf.py"
