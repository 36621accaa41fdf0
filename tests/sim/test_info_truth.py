"""What a bridge needs from ``info`` (limits, latency, cycle, version), and self-contacts flagged in truth."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from taskqp import protocol as p
from taskqp.interfaces.base import Sensors
from taskqp.interfaces.zenoh import ZenohInterface
from taskqp.robot.model import load_robot
from taskqp.robot.module import load_robot_module
from taskqp.sim.cli import default_sim_config
from taskqp.sim.config import SimConfig
from taskqp.sim.robot import SimRobot

Connect = Callable[..., tuple[ZenohInterface, Sensors]]


def test_info_carries_limits_latency_cycle_and_version(
    spawn_robot: Callable[..., Any], connect: Connect
) -> None:
    proc = spawn_robot("--realtime")
    interface, _ = connect(proc)
    info = interface.info
    assert info is not None and info.limits is not None
    model = load_robot("pepper")
    sim = SimRobot(load_robot_module("pepper"), SimConfig.load(default_sim_config("pepper")))
    np.testing.assert_array_equal(info.limits.lower, sim.sim_model.lower)  # what commands are clamped into
    np.testing.assert_array_equal(info.limits.upper, sim.sim_model.upper)
    np.testing.assert_array_equal(info.limits.velocity, model.limits.velocity)  # the URDF's, rad/s
    np.testing.assert_array_equal(info.limits.effort, sim.sim_model.effort)  # the motors' saturation, N·m
    assert np.all(np.isfinite(info.limits.velocity)) and np.all(np.asarray(info.limits.effort) > 0)
    assert (info.protocol, info.control_dt, info.latency_cycles, info.command_window) == (2, 0.012, 1, 3)
    assert interface.latency_cycles == 1  # what plugins read through ctrl.interface


def test_unbounded_limits_travel_as_null() -> None:
    joints = ["a", "b"]
    limits = p.InfoLimits([-1.0, -2.0], [1.0, 2.0], [3.0, np.inf], [np.inf, 5.0])
    info = p.Info("r", joints, 0.01, "realtime", limits=limits, latency_cycles=0)
    assert b'"velocity": [3.0, null]' in info.to_json()
    assert p.Info.from_json(info.to_json()) == info


# A left-arm posture that presses the wrist on the torso (found by sampling the arm's joint ranges).
WRIST_ON_TORSO = {
    "LShoulderPitch": 1.628,
    "LShoulderRoll": 0.362,
    "LElbowYaw": 0.514,
    "LElbowRoll": -1.432,
    "LWristYaw": 1.213,
}


def test_self_contacts_are_flagged_in_truth() -> None:
    sim = SimRobot(load_robot_module("pepper"), SimConfig.load(default_sim_config("pepper")))
    q = sim.default_q.copy()
    for name, value in WRIST_ON_TORSO.items():
        q[sim.joint_names.index(name)] = value
    for _ in range(80):
        sim.step(q)
    truth = sim.truth()
    assert truth.self_contacts == {"torso", "l_wrist"} and set(truth.contacts) >= truth.self_contacts
    # on the wire: the entry's flag bit, so that a consumer can tell them from external contacts
    bodies = sim.sim_model.link_bodies
    links = p.JointLayout(sorted(bodies, key=bodies.__getitem__))
    layout = p.JointLayout(sim.joint_names)
    t = truth
    msg = p.TruthMsg(
        t.cycle, t.time, t.q, t.motor_q, t.qdot, t.tau, t.external, t.contacts, 1, t.self_contacts
    )
    decoded = p.decode_truth(layout, links, p.encode_truth(layout, links, msg))
    assert decoded.self_contacts == {"torso", "l_wrist"}
    assert set(decoded.contacts) == set(truth.contacts)
