"""Robot modules written for URDFs we did not write: Unitree Z1 from example-robot-data.

The Z1's URDF names a fixed joint and its child link ``gripperStator``; pinocchio then holds two
frames of that name, and asking for it without a frame type raises.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from taskqp.cli import main
from taskqp.controller import Controller
from taskqp.errors import ConfigError
from taskqp.registry import registry
from taskqp.robot.model import RobotModel, load_robot
from tests.core.test_registry import make_dist

Z1 = """\
name: z1
urdf: "example-robot-data:z1_description/urdf/z1.urdf"
frames: [gripperStator, link06]
self_collision: {mode: auto}
"""


def write_module(folder: Path, text: str = Z1, name: str = "z1.yaml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(text)
    return folder / name


def test_a_link_and_a_joint_of_one_name_mean_the_link(tmp_path: Path) -> None:
    robot = load_robot(str(write_module(tmp_path)))
    frame = robot.model.frames[robot.frame_id("gripperStator")]
    assert frame.type == pin.FrameType.BODY
    assert robot.frame_id("gripperStator") == robot.model.getFrameId("gripperStator", pin.FrameType.BODY)
    # and a task on it drives the gripper there, through the whole controller
    target = [0.25, 0.05, 0.30]
    config = {
        "robot": str(tmp_path / "z1.yaml"),
        "tasks": [
            {"type": "position", "frame": "gripperStator", "position": target, "stiffness": 50, "weight": 10},
            {"type": "posture", "weight": 0.01},
        ],
        "constraints": [{"type": "joint_limits"}],
    }
    from taskqp.config import ControllerConfig

    controller = Controller(ControllerConfig.model_validate(config))
    controller.run(2.0)
    reached = controller.state.frame_placement(robot.frame_id("gripperStator")).translation
    assert controller.solver_failures == 0
    assert np.linalg.norm(reached - target) < 1e-3, reached


def test_a_fixed_joint_in_joints_is_not_a_1dof_joint(tmp_path: Path) -> None:
    path = write_module(tmp_path, Z1 + "joints: [joint1, gripperStator]\n")
    with pytest.raises(ConfigError) as err:
        load_robot(str(path))
    assert str(err.value) == (
        f"{path}: joints[1]: joint 'gripperStator' is not a 1-DoF joint (the URDF makes it fixed); "
        "only revolute and prismatic joints can be controlled"
    )


def test_a_urdf_pinocchio_cannot_read_is_a_located_error(tmp_path: Path) -> None:
    (tmp_path / "bad.urdf").write_text('<robot name="bad"><link name="a"/><joint name="j" type="revolute">')
    path = write_module(tmp_path, "name: bad\nurdf: bad.urdf\n", "bad.yaml")
    with pytest.raises(ConfigError, match=r"bad\.yaml: urdf: pinocchio cannot load .*bad\.urdf"):
        load_robot(str(path))


def test_robots_lists_broken_modules_as_unavailable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Three third-party modules: the Z1 (loads), one with an unreadable URDF, one whose package is gone.
    The listing goes on past each broken one and says why."""
    site = tmp_path / "site"
    write_module(site / "vendor_z1", Z1)
    (site / "vendor_z1" / "__init__.py").write_text("")
    write_module(site / "vendor_bad", "name: aaa_bad\nurdf: bad.urdf\n", "aaa_bad.yaml")
    (site / "vendor_bad" / "__init__.py").write_text("")
    (site / "vendor_bad" / "bad.urdf").write_text("<robot name='bad'><joint name='j' type='revolute'/>")
    make_dist(site, "vendor-z1", "z1 = vendor_z1", group="taskqp.robots")
    make_dist(site / "b", "vendor-bad", "aaa_bad = vendor_bad\nnopkg = vendor_missing", group="taskqp.robots")
    monkeypatch.setattr(sys, "path", [str(site), str(site / "b"), *sys.path])
    registry.cache_clear()
    try:
        assert main(["robots"]) == 0
    finally:
        registry.cache_clear()
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert "7 joints, frames: gripperStator, link06" in lines["z1"]
    assert "unavailable:" in lines["aaa_bad"] and "pinocchio cannot load" in lines["aaa_bad"]
    assert "unavailable:" in lines["nopkg"] and "vendor_missing" in lines["nopkg"]
    assert "15 joints" in lines["pepper"]  # listed after the broken ones (alphabetical order)


def test_robots_name_inspects_a_module(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_module(tmp_path)
    assert main(["robots", str(path)]) == 0
    out = capsys.readouterr().out
    robot = load_robot(str(path))
    assert out.startswith("z1: 7 controlled joints")
    lines = out.splitlines()
    joint1 = next(line for line in lines if line.strip().startswith("joint1 "))
    lower, upper = (float(v) for v in joint1.split()[1:3])
    assert (lower, upper) == (round(robot.limits.lower[0], 4), round(robot.limits.upper[0], 4))
    assert any(line.startswith("links (10): world, link00") and "gripperStator" in line for line in lines)
    assert any(line.startswith("fixed joints (2): base_static_joint, gripperStator") for line in lines)
    # the printed pair distances are the geometry's at the default posture
    geom = robot.geometry_model
    data, gdata = robot.model.createData(), robot.geometry_data()
    pin.computeDistances(robot.model, data, geom, gdata, robot.default_q)
    pair = robot.collision_pairs[0]
    d = gdata.distanceResults[pair.geometry_pair_index].min_distance
    assert any(line.strip().startswith(f"{pair.body1} – {pair.body2}: ") for line in lines)
    printed = next(line for line in lines if line.strip().startswith(f"{pair.body1} – {pair.body2}: "))
    assert float(printed.split(": ")[1]) <= round(1e3 * d, 1)  # the smallest over the link pair's geometries
    pin.framesForwardKinematics(robot.model, data, robot.default_q)
    positions = lines[next(i for i, line in enumerate(lines) if line.startswith("link (and module")) :]
    stator = next(line for line in positions if line.split()[0] == "gripperStator")
    xyz = data.oMf[robot.frame_id("gripperStator")].translation
    assert [float(v) for v in stator.split()[1:]] == [round(v, 4) + 0.0 for v in xyz]


def test_package_dirs_reach_example_robot_data_meshes(tmp_path: Path) -> None:
    """docs/robot-modules.md: a copy of the Z1's URDF (package://example-robot-data/robots/...) finds
    the meshes through `package_dirs: ["example-robot-data:../.."]`; without it the error is located."""
    from taskqp.robot.module import example_robot_data_dir

    urdf = (example_robot_data_dir() / "z1_description" / "urdf" / "z1.urdf").read_text()
    assert "package://example-robot-data/robots/z1_description/meshes/" in urdf
    (tmp_path / "my_arm.urdf").write_text(urdf)
    with_dirs = write_module(
        tmp_path, "name: arm\nurdf: my_arm.urdf\npackage_dirs: ['example-robot-data:../..']\n"
    )
    reference = load_robot(str(write_module(tmp_path / "erd", Z1)))
    robot = load_robot(str(with_dirs))

    def shapes(r: RobotModel) -> list[tuple[str, int]]:
        return [
            (type(o.geometry).__name__, getattr(o.geometry, "num_points", 0))
            for o in r.geometry_model.geometryObjects
        ]

    assert shapes(robot) == shapes(reference) and any(n > 0 for _, n in shapes(robot))  # meshes read
    bare = load_robot(str(write_module(tmp_path, "name: arm\nurdf: my_arm.urdf\n", "bare.yaml")))
    with pytest.raises(ConfigError, match=r"bare\.yaml: package_dirs: collision geometry of my_arm\.urdf: "):
        bare.geometry_model  # noqa: B018
