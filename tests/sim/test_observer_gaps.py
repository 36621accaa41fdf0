"""The contact observer across gaps in the link: a realtime robot process and the controller with
``contact_observer`` (the shipped models) over Zenoh, a faulty relay between them cutting runs of
states and of commands and dropping, delaying, duplicating and reordering others. Free motion, nothing
touches the arm (the simulator's truth says so): no contact may be flagged, and every residual the
observer publishes pairs a command with the reading that answers it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from taskqp import protocol as p
from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.zenoh_config import open_session
from tests.sim.rawclient import KEYS, LAYOUT
from tests.sim.relay import FaultyRelay

JOINTS = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"]
STEPS = 3333  # 40 s of control at least, and on until the observer has judged JUDGED steps
JUDGED = 1000  # steps with a residual and no hold-off (on a loaded machine the link is irregular more often)
MAX_STEPS = 15000  # 180 s
OFFSET = 2  # the shipped card's latency_cycles (1) + 1
# Runs of states cut (the controller waits, the robot holds then watchdog-holds at 40 × 12 ms) and of
# commands cut (the controller goes on, the robot holds the last one: the arm falls behind, then
# catches up), each once every 300 messages, lengths in turn.
GAPS = {"state": (300, (1, 3, 10, 40)), "command": (300, (30, 1, 5, 2))}


def _config(endpoint: str) -> ControllerConfig:
    return ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "timestep": 0.012,
            "integration": "open_loop",
            "interface": {
                "type": "zenoh",
                "robot": "relayed",
                "endpoint": endpoint,
                "connect_timeout": 60,
                "timeout": 10,  # s: a loaded machine can stall the robot for more than the 2 s default
            },
            "tasks": [{"type": "posture", "stiffness": 100.0}],
            "constraints": [{"type": "joint_limits"}, {"type": "self_collision"}],
            "plugins": [
                # the collector's free motion (etc/pepper_random_free_motion.yaml), at training's
                # slower speeds: without gaps these models flag none of it (max |r| 2.0° < δ = 2.5°)
                {
                    "type": "random_posture",
                    "joints": JOINTS,
                    "hold": [0.1, 1.0],
                    "margin": 0.02,
                    "speed": [0.3, 1.0],
                    "retarget": 0.3,
                    "clearance": 0.025,
                    "seed": 7,
                },
                {"type": "contact_observer", "models": "pepper"},
            ],
        }
    )


def test_no_phantom_contact_from_gaps_and_every_residual_pairs_a_command_with_its_reading(
    spawn_robot: Callable[..., Any], tmp_path: Path
) -> None:
    robot = spawn_robot("--realtime")
    relay = FaultyRelay(robot.endpoint, rate=0.005, gaps=GAPS)
    links = p.JointLayout(relay.info.links)
    watcher = open_session("controller", endpoint=robot.endpoint)  # the robot's own truth, unfaulted
    truths: list[p.TruthMsg] = []
    sub = watcher.declare_subscriber(
        KEYS.truth, lambda s: truths.append(p.decode_truth(LAYOUT, links, s.payload.to_bytes()))
    )
    log_path = tmp_path / "log.parquet"
    try:
        ctrl = Controller(_config(relay.endpoint), log_path=str(log_path))
        judged = 0

        def count(done: int) -> None:
            nonlocal judged
            judged += done > OFFSET and not ctrl.datastore.get("contact_observer.held_off", np.ndarray)

        def enough() -> bool:
            return ctrl.iteration >= MAX_STEPS or (ctrl.iteration >= STEPS and judged >= JUDGED)

        ctrl.run(None, should_stop=enough, on_step=count)
    finally:
        relay.close()
        sub.undeclare()
        watcher.close()
    assert len(truths) > STEPS / 2
    touched = [t.seq for t in truths if t.contacts]
    assert not touched, f"the arm touched something at cycles {touched[:10]}: not free motion"
    assert min(relay.faults.values()) > 0 and all(relay.cut.values()), relay.faults

    log = pq.read_table(log_path)
    seq = np.asarray(log["seq"]).astype(int)
    row = {s: i for i, s in enumerate(seq.tolist())}
    col = {name: np.asarray(log[name]) for name in log.column_names}
    for joint in JOINTS:
        flag = col[f"contact_observer.contact.{joint}"]
        assert not flag.any(), f"{joint}: phantom contact at cycles {seq[flag == 1.0][:10].tolist()}"
    held_off = col["contact_observer.held_off"] == 1.0
    # Every gap cut by the relay was seen: the state after a cut run of states, and the state after a
    # cut command (the robot reports the command it applied last, not the answer to the state before).
    after_cut_states = [row[s] for s in sorted(set(seq.tolist())) if s - 1 in relay.cut["state"]]
    after_cut_commands = [row[c + 1] for c in relay.cut["command"] if c + 1 in row]
    assert len(after_cut_states) >= 8 and len(after_cut_commands) >= 8
    assert held_off[after_cut_states].all() and held_off[after_cut_commands].all()

    judged = np.flatnonzero(~held_off)
    judged = judged[judged >= OFFSET]  # warm-up: nothing to pair yet
    assert len(judged) >= JUDGED, f"observer judged only {len(judged)} of {len(seq)} steps"
    for joint in JOINTS:
        eps, q_d, q = col[f"contact_observer.eps.{joint}"], col[f"q_d.{joint}"], col[f"q.{joint}"]
        # The reading of state k answers the command sent for state k − offset, which must exist.
        answered = np.array([row.get(s - OFFSET, -1) for s in seq[judged]])
        assert (answered >= 0).all(), seq[judged][answered < 0][:10]
        assert np.allclose(eps[judged], q_d[answered] - q[judged], atol=1e-12, rtol=0), joint
        r = col[f"contact_observer.r.{joint}"]
        assert np.allclose(r, eps - col[f"contact_observer.eps_exp.{joint}"], atol=1e-12, rtol=0)
    assert np.ptp(col["contact_observer.eps.LShoulderPitch"][judged]) > np.radians(0.5)  # it moved
