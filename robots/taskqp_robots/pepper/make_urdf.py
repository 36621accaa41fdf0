"""Write ``pepper.urdf`` (next to this file) from tables of facts about Pepper 1.0.

The numbers come from ../shared/reference/pepper-model-facts.md, which took them from the ROS
``pepper_description`` URDF (ros-naoqi/pepper_robot, Apache-2.0). The tables below are written in the ROS,
torso-rooted frames; :func:`reroot` turns the leg chain around so that the model is rooted at the floor
(``base_footprint``). The collision primitives are our own, sized from the bounding boxes of section 6.

Run ``python make_urdf.py`` after changing a table; the tests in tests/robots/test_pepper_facts.py check
the result against the fact sheet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

Vec3 = tuple[float, float, float]
ZERO: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Limit:
    lower: float  # rad
    upper: float  # rad
    velocity: float  # rad/s
    effort: float  # N·m


@dataclass(frozen=True)
class Joint:
    name: str
    type: Literal["revolute", "fixed"]
    parent: str
    child: str
    xyz: Vec3
    rpy: Vec3 = ZERO
    axis: Vec3 | None = None
    limit: Limit | None = None


@dataclass(frozen=True)
class Inertial:
    mass: float  # kg
    com: Vec3  # m, in the link frame
    inertia: tuple[float, float, float, float, float, float]  # ixx iyy izz ixy ixz iyz about the COM


@dataclass(frozen=True)
class Shape:
    kind: Literal["box", "sphere", "cylinder"]
    size: tuple[float, ...]  # box: full lengths (x, y, z); sphere: (radius,); cylinder: (radius, length)
    xyz: Vec3  # centre, in the link frame
    rpy: Vec3 = ZERO  # a cylinder's axis is the z axis of this frame


# --- Joints, ROS pepper.urdf (fact sheet table 2), torso-rooted --------------------------------------
X: Vec3 = (1.0, 0.0, 0.0)
Y: Vec3 = (0.0, 1.0, 0.0)
Z: Vec3 = (0.0, 0.0, 1.0)
ELBOW_PITCH = -0.157079
LIM_BIG = Limit(-2.08567, 2.08567, 7.33998, 5.428)  # HeadYaw, ShoulderPitch, ElbowYaw
LIM_ROLL_POS = Limit(0.00872665, 1.56207, 9.22756, 2.666)  # LShoulderRoll, RElbowRoll
LIM_ROLL_NEG = Limit(-1.56207, -0.00872665, 9.22756, 2.666)  # RShoulderRoll, LElbowRoll
LIM_WRIST = Limit(-1.82387, 1.82387, 17.3835, 0.2014)


def rev(name: str, parent: str, child: str, xyz: Vec3, axis: Vec3, limit: Limit, rpy: Vec3 = ZERO) -> Joint:
    return Joint(name, "revolute", parent, child, xyz, rpy, axis, limit)


def fixed(name: str, parent: str, child: str, xyz: Vec3, rpy: Vec3 = ZERO) -> Joint:
    return Joint(name, "fixed", parent, child, xyz, rpy)


ROS_JOINTS: list[Joint] = [
    rev("HeadYaw", "torso", "Neck", (-0.038, 0, 0.1699), Z, LIM_BIG),
    rev("HeadPitch", "Neck", "Head", ZERO, Y, Limit(-0.706858, 0.637045, 9.22756, 2.666)),
    rev("HipRoll", "torso", "Hip", (2e-05, 0, -0.139), X, Limit(-0.514872, 0.514872, 2.27032, 10.1884)),
    rev("HipPitch", "Hip", "Pelvis", (0, 0, -0.079), Y, Limit(-1.03847, 1.03847, 2.93276, 19.787)),
    rev("KneePitch", "Pelvis", "Tibia", (0, 0, -0.268), Y, Limit(-0.514872, 0.514872, 2.93276, 27.702)),
    fixed("base_footprint_joint", "Tibia", "base_footprint", (0, 0, -0.334)),
    # Wheels: continuous in ROS, fixed links here (the model has a fixed base).
    fixed("WheelFL_fixedjoint", "Tibia", "WheelFL_link", (0.09, 0.155, -0.264), (0, 0, 1.07517)),
    fixed("WheelFR_fixedjoint", "Tibia", "WheelFR_link", (0.09, -0.155, -0.264), (0, 0, -1.07517)),
    fixed("WheelB_fixedjoint", "Tibia", "WheelB_link", (-0.17, 0, -0.264), (0, 0, -3.14159)),
    # Left arm
    rev("LShoulderPitch", "torso", "LShoulder", (-0.057, 0.14974, 0.08682), Y, LIM_BIG),
    rev("LShoulderRoll", "LShoulder", "LBicep", ZERO, Z, LIM_ROLL_POS),
    rev("LElbowYaw", "LBicep", "LElbow", (0.1812, 0.015, 0.00013), X, LIM_BIG, (0, ELBOW_PITCH, 0)),
    rev("LElbowRoll", "LElbow", "LForeArm", ZERO, Z, LIM_ROLL_NEG),
    rev("LWristYaw", "LForeArm", "l_wrist", (0.15, 0, 0), X, LIM_WRIST),
    # The hand is rigid: ROS's LHand joint (and its 14 mimic finger joints) become one fixed joint.
    fixed("l_gripper_fixedjoint", "l_wrist", "l_gripper", (0.025, 0, 0)),
    # Right arm
    rev("RShoulderPitch", "torso", "RShoulder", (-0.057, -0.14974, 0.08682), Y, LIM_BIG),
    rev("RShoulderRoll", "RShoulder", "RBicep", ZERO, Z, LIM_ROLL_NEG),
    rev("RElbowYaw", "RBicep", "RElbow", (0.1812, -0.015, 0.00013), X, LIM_BIG, (0, ELBOW_PITCH, 0)),
    rev("RElbowRoll", "RElbow", "RForeArm", ZERO, Z, LIM_ROLL_POS),
    rev("RWristYaw", "RForeArm", "r_wrist", (0.15, 0, 0), X, LIM_WRIST),
    fixed("r_gripper_fixedjoint", "r_wrist", "r_gripper", (0.025, 0, 0)),
]

# --- Inertials, ROS pepper.urdf (fact sheet table 3): COM and tensor about the COM, link frame --------
WHEEL = Inertial(1.58028, ZERO, (0.00299756, 0.00303229, 0.00296585, 6.3068e-07, 5.56903e-06, -9.0408e-07))
HAND = Inertial(2e-06, ZERO, (1.1e-09, 1.1e-09, 1.1e-09, 0, 0, 0))

ROS_INERTIALS: dict[str, Inertial] = {
    "torso": Inertial(
        3.99533, (0.00322, 0, -0.01029), (0.0452761, 0.0432702, 0.0258881, 0, 0.00499091, -0.000266886)
    ),
    "Neck": Inertial(
        0.27391,
        (-0.00207, 0, -0.02636),
        (0.000343501, 0.000493898, 0.000215252, 0, -1.88563e-05, 2.09863e-06),
    ),
    "Head": Inertial(
        1.51893, (0.00312, 0, 0.11152), (0.00597209, 0.0059054, 0.00570374, 0, 0.000125138, 4.3428e-07)
    ),
    "Hip": Inertial(
        1.02338, (0.00032, 0, -0.06039), (0.00502422, 0.00640971, 0.00441082, 0, -2.54911e-05, 0.000159449)
    ),
    "Pelvis": Inertial(
        2.45917, (0.00237, 0, -0.09654), (0.034351, 0.0303122, 0.0143771, 0, 0.000223034, -8.37542e-05)
    ),
    "Tibia": Inertial(
        11.6015,
        (0.00220451, 0, -0.185729),
        (0.129229, 0.122839, 0.108168, -0.000401943, 0.00048556, -1.01666e-08),
    ),
    "LShoulder": Inertial(
        0.3125,
        (0.00018, -0.01856, 0.00099),
        (0.000361198, 0.000137229, 0.000399194, -1.98347e-06, 6.35907e-07, -5.68878e-06),
    ),
    "LBicep": Inertial(
        0.50527,
        (0.08151, 0.01284, -0.01017),
        (0.000500872, 0.00126284, 0.00115718, -3.55918e-05, 8.51263e-05, 9.06813e-06),
    ),
    "LElbow": Inertial(
        0.27495,
        (-0.02297, -0.00019, 0.00119),
        (0.000122971, 0.000331766, 0.000303047, 9.86024e-07, -2.55838e-05, -1.98925e-06),
    ),
    # SoftBank's forearm tensor has its least-inertia axis along z although the forearm lies along x
    # (fact sheet section 3): kept as is, faithful to the source data.
    "LForeArm": Inertial(
        0.16579,
        (0.0593, 0.00271, -0.01014),
        (0.00156513, 0.00173219, 0.000273081, 1.47517e-05, -6.05746e-05, -1.7619e-07),
    ),
    "l_wrist": Inertial(
        0.27555,
        (0.03536, -0.00072, -0.00207),
        (0.000151643, 0.000431099, 0.000456172, 1.06629e-05, 2.89509e-06, -3.13715e-06),
    ),
    "l_gripper": HAND,
    "RShoulder": Inertial(
        0.3125,
        (0.00018, 0.01856, 0.00099),
        (0.000361198, 0.000137229, 0.000399194, 1.98347e-06, 6.35907e-07, 5.68878e-06),
    ),
    "RBicep": Inertial(
        0.50527,
        (0.08151, -0.01284, -0.01017),
        (0.000500872, 0.00126284, 0.00115718, 3.55918e-05, 8.51263e-05, -9.06813e-06),
    ),
    "RElbow": Inertial(
        0.27495,
        (-0.02297, 0.00019, 0.00119),
        (0.000122971, 0.000331766, 0.000303047, -9.86024e-07, -2.55838e-05, 1.98925e-06),
    ),
    "RForeArm": Inertial(
        0.16579,
        (0.0593, -0.00271, -0.01014),
        (0.00156513, 0.00173219, 0.000273081, -1.47517e-05, -6.05746e-05, 1.7619e-07),
    ),
    "r_wrist": Inertial(
        0.27555,
        (0.03536, 0.00072, -0.00207),
        (0.000151643, 0.000431099, 0.000456172, -1.06629e-05, 2.89509e-06, 3.13715e-06),
    ),
    "r_gripper": HAND,
    "WheelFL_link": WHEEL,
    "WheelFR_link": WHEEL,
    "WheelB_link": WHEEL,
}

# --- Collision primitives (our choice), in the ROS link frames -----------------------------------------
# Sized from the bounding boxes of the SoftBank collision meshes (fact sheet section 6). One primitive per
# link. Some are smaller than the boxes so that the self-collision pairs are apart at rest (see
# robots/taskqp_robots/pepper.yaml): a box is fuller than the rounded shell it stands for.
HALF_PI = math.pi / 2
ALONG_X: Vec3 = (0.0, HALF_PI, 0.0)  # rpy turning a cylinder's z axis onto x

LEFT_SHAPES: dict[str, Shape] = {
    "LShoulder": Shape("sphere", (0.04,), ZERO),
    # x 0…0.17; r 0.035 rather than the box's 0.042, centred at the box's y, to clear the torso
    "LBicep": Shape("cylinder", (0.035, 0.17), (0.085, 0.015, 0.0), ALONG_X),
    "LElbow": Shape("sphere", (0.033,), ZERO),
    "LForeArm": Shape("cylinder", (0.035, 0.08), (0.045, 0.0, 0.0), ALONG_X),  # x 0.005…0.085
    "l_wrist": Shape("box", (0.157, 0.088, 0.07), (0.0153, -0.0022, 0.0009)),  # wrist and hand
}
BODY_SHAPES: dict[str, Shape] = {
    # y ±0.10 instead of the mesh's ±0.144, whose box takes in the shoulder housings and the arms' path
    "torso": Shape("box", (0.284, 0.2, 0.305), (0.0048, 0.0, 0.0164)),
    "Neck": Shape("cylinder", (0.033, 0.062), (0.0, 0.0, 0.004)),
    "Head": Shape("sphere", (0.105,), (0.0033, 0.0, 0.1125)),
    "Hip": Shape("box", (0.164, 0.098, 0.212), (0.0012, 0.0, -0.0611)),
    "Pelvis": Shape("box", (0.171, 0.21, 0.327), (0.0068, 0.0, -0.0946)),  # y ±0.105, not ±0.12
    "Tibia": Shape("box", (0.429, 0.462, 0.358), (-0.0352, 0.0, -0.128)),  # the base
}


def mirror(shape: Shape) -> Shape:
    """The right-side counterpart of a left-side shape (y flipped)."""
    x, y, z = shape.xyz
    return replace(shape, xyz=(x, -y, z))


RIGHT_NAMES = {
    "LShoulder": "RShoulder",
    "LBicep": "RBicep",
    "LElbow": "RElbow",
    "LForeArm": "RForeArm",
    "l_wrist": "r_wrist",
}
ROS_SHAPES: dict[str, Shape] = {
    **BODY_SHAPES,
    **LEFT_SHAPES,
    **{RIGHT_NAMES[k]: mirror(s) for k, s in LEFT_SHAPES.items()},
}

# The leg chain, from the floor up: these joints get their parent and child swapped.
REVERSED_CHAIN = ("base_footprint_joint", "KneePitch", "HipPitch", "HipRoll")
ROOT = "base_footprint"


def sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def neg(a: Vec3) -> Vec3:
    return (-a[0], -a[1], -a[2])


@dataclass(frozen=True)
class Model:
    joints: list[Joint]
    inertials: dict[str, Inertial]
    shapes: dict[str, Shape]


def reroot(joints: list[Joint], inertials: dict[str, Inertial], shapes: dict[str, Shape]) -> Model:
    """Root the tree at ``base_footprint`` by reversing :data:`REVERSED_CHAIN`.

    A reversed revolute joint makes its old parent P the new child, and P's frame moves to the joint
    (``shift[P]`` = the joint origin in the old P frame). Everything written in a moved frame (COM,
    collision shapes, child joint origins) is moved by the opposite offset; the frames stay parallel (the
    reversed joints have no rotation), so tensors are unchanged. The axis is negated so that a positive
    angle still rotates the old child relative to the old parent the same way. The fixed
    ``base_footprint_joint`` is reversed without moving Tibia's frame.
    """
    by_name = {j.name: j for j in joints}
    shift: dict[str, Vec3] = {}
    reversed_joints: dict[str, Joint] = {}
    for name in REVERSED_CHAIN:
        j = by_name[name]
        assert j.rpy == ZERO, f"{name}: reversing a rotated joint origin is not implemented"
        new_parent, new_child = j.child, j.parent
        s_parent = shift.get(new_parent, ZERO)
        if j.type == "revolute":
            assert j.axis is not None
            shift[new_child] = j.xyz
            reversed_joints[name] = replace(
                j, parent=new_parent, child=new_child, xyz=neg(s_parent), axis=neg(j.axis)
            )
        else:
            reversed_joints[name] = replace(
                j, parent=new_parent, child=new_child, xyz=sub(neg(j.xyz), s_parent)
            )
    out = [
        reversed_joints.get(j.name) or replace(j, xyz=sub(j.xyz, shift.get(j.parent, ZERO))) for j in joints
    ]
    new_inertials = {k: replace(v, com=sub(v.com, shift.get(k, ZERO))) for k, v in inertials.items()}
    new_shapes = {k: replace(v, xyz=sub(v.xyz, shift.get(k, ZERO))) for k, v in shapes.items()}
    return Model(tree_order(out), new_inertials, new_shapes)


def tree_order(joints: list[Joint]) -> list[Joint]:
    """Joints in depth-first order from :data:`ROOT`, keeping the table order among siblings."""
    ordered: list[Joint] = []

    def visit(link: str) -> None:
        for j in joints:
            if j.parent == link:
                ordered.append(j)
                visit(j.child)

    visit(ROOT)
    assert len(ordered) == len(joints), "the joints do not form a tree rooted at base_footprint"
    return ordered


def fmt(v: float) -> str:
    return "0" if v == 0 else f"{v:.10g}"


def vec(v: tuple[float, ...]) -> str:
    return " ".join(fmt(x) for x in v)


HEADER = """\
<!--
  Pepper 1.0 (SoftBank Robotics, "JulietteY20MP") for taskqp. Generated by make_urdf.py; edit that, not this.

  Sources: ../shared/reference/pepper-model-facts.md (joint origins, axes, limits and inertials), which
  took its numbers from ros-naoqi/pepper_robot pepper_description/urdf/pepper1.0_generated_urdf/pepper.urdf
  (Apache-2.0). No SoftBank mesh is used or referenced (they are CC BY-NC-ND): all geometry is primitive.

  Choices:
  * Fixed base rooted at the floor: base_footprint is the root link and the world frame. The ROS leg chain
    (torso -> HipRoll -> Hip -> HipPitch -> Pelvis -> KneePitch -> Tibia -> base_footprint) is reversed:
    base_footprint -fixed-> Tibia (0.334 up) -KneePitch-> Pelvis -HipPitch-> Hip -HipRoll-> torso.
    Each reversed child's frame sits at its joint, so Pelvis's frame is at the knee, Hip's at the hip-pitch
    axis and torso's at the hip-roll axis (0.681 m above the floor, 0.139 m below the ROS torso frame).
    COMs, shapes and child joint origins of those links are moved by the same offsets, so every link's
    world COM at q=0 is the ROS one (Tibia 0.148, Pelvis 0.506, Hip 0.621, torso 0.810 m). Reversed axes
    are negated: a joint angle means the same as in the ROS URDF.
  * Wheels: fixed links (WheelFL/FR/B_link, 1.58028 kg each) on Tibia, so the total mass is 28.68 kg.
  * Hands are rigid: no LHand/RHand or finger joints. l_gripper/r_gripper are fixed at the LHand origin
    (0.025 0 0) of the wrist and carry the ROS hand-link mass (2e-6 kg); the finger links are dropped.
  * Inertials are SoftBank's as given, including the odd forearm tensor (least inertia about z although
    the forearm lies along x): faithful to the source data.
  * Collision: one box/sphere/cylinder per link, sized from the bounding boxes of SoftBank's collision
    meshes: spheres for shoulders, elbows and head, cylinders for upper arms, forearms and neck, boxes for
    hands, torso, hip, pelvis and base. Torso (y +-0.10), pelvis (y +-0.105) and upper arms (r 0.035)
    are smaller than the boxes so that the self-collision pairs of pepper.yaml are apart at rest. The
    visuals are the same primitives (no collision in MuJoCo: contype 0).
  * No damping, friction or rotor inertia: no source gives them.
-->
"""

MATERIALS = {"white": "0.92 0.92 0.92 1", "grey": "0.35 0.35 0.38 1"}


def shape_xml(tag: str, shape: Shape, material: str | None) -> list[str]:
    if shape.kind == "box":
        geom = f'<box size="{vec(shape.size)}"/>'
    elif shape.kind == "sphere":
        geom = f'<sphere radius="{fmt(shape.size[0])}"/>'
    else:
        geom = f'<cylinder radius="{fmt(shape.size[0])}" length="{fmt(shape.size[1])}"/>'
    lines = [
        f"    <{tag}>",
        f'      <origin xyz="{vec(shape.xyz)}" rpy="{vec(shape.rpy)}"/>',
        f"      <geometry>{geom}</geometry>",
    ]
    if material is not None:
        lines.append(f'      <material name="{material}"/>')
    return [*lines, f"    </{tag}>"]


def link_xml(name: str, inertial: Inertial | None, shape: Shape | None) -> list[str]:
    if inertial is None and shape is None:
        return [f'  <link name="{name}"/>']
    lines = [f'  <link name="{name}">']
    if inertial is not None:
        i = inertial.inertia
        lines += [
            "    <inertial>",
            f'      <origin xyz="{vec(inertial.com)}" rpy="0 0 0"/>',
            f'      <mass value="{fmt(inertial.mass)}"/>',
            f'      <inertia ixx="{fmt(i[0])}" iyy="{fmt(i[1])}" izz="{fmt(i[2])}"'
            f' ixy="{fmt(i[3])}" ixz="{fmt(i[4])}" iyz="{fmt(i[5])}"/>',
            "    </inertial>",
        ]
    if shape is not None:
        material = "grey" if name in ("Tibia", "Neck", "LElbow", "RElbow") else "white"
        lines += shape_xml("visual", shape, material)
        lines += shape_xml("collision", shape, None)
    return [*lines, "  </link>"]


def joint_xml(j: Joint) -> list[str]:
    lines = [
        f'  <joint name="{j.name}" type="{j.type}">',
        f'    <parent link="{j.parent}"/>',
        f'    <child link="{j.child}"/>',
        f'    <origin xyz="{vec(j.xyz)}" rpy="{vec(j.rpy)}"/>',
    ]
    if j.axis is not None:
        lines.append(f'    <axis xyz="{vec(j.axis)}"/>')
    if j.limit is not None:
        lim = j.limit
        lines.append(
            f'    <limit lower="{fmt(lim.lower)}" upper="{fmt(lim.upper)}"'
            f' velocity="{fmt(lim.velocity)}" effort="{fmt(lim.effort)}"/>'
        )
    return [*lines, "  </joint>"]


def urdf_text(model: Model) -> str:
    lines = ['<?xml version="1.0"?>', HEADER.rstrip("\n"), '<robot name="pepper">']
    lines.append("  <!-- MuJoCo: keep the fixed links (frames of interest) and the visual primitives. -->")
    lines.append('  <mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>')
    lines += [f'  <material name="{k}"><color rgba="{v}"/></material>' for k, v in MATERIALS.items()]
    lines += link_xml(ROOT, None, None)
    for j in model.joints:
        lines += joint_xml(j)
        lines += link_xml(j.child, model.inertials.get(j.child), model.shapes.get(j.child))
    return "\n".join([*lines, "</robot>", ""])


def build() -> Model:
    return reroot(ROS_JOINTS, ROS_INERTIALS, ROS_SHAPES)


def main() -> None:
    path = Path(__file__).with_name("pepper.urdf")
    path.write_text(urdf_text(build()))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
