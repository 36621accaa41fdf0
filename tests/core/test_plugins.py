"""Built-in plugins through the contract kit; datastore typing; the log's columns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp.datastore import DataStore
from taskqp.errors import TaskqpError
from taskqp.testing import check_plugin
from tests.conftest import robot

CONTROLLER = {
    "robot": "pepper",
    "tasks": [{"type": "posture", "stiffness": 10.0}],
    "constraints": [{"type": "joint_limits"}],
}


def test_random_posture_contract() -> None:
    check_plugin(
        "random_posture", {"hold": [0.05, 0.1], "joints": ["LShoulderPitch", "LElbowRoll"]}, CONTROLLER
    )


@pytest.mark.parametrize("interpolate", [False, True])
def test_posture_sequence_contract(interpolate: bool) -> None:
    check_plugin(
        "posture_sequence",
        {
            "waypoints": [
                {"at": 0.0, "target": {"LShoulderPitch": 0.2}},
                {"at": 0.3, "target": {"LShoulderPitch": -0.2}},
            ],
            "interpolate": interpolate,
        },
        CONTROLLER,
    )


def test_posture_sequence_reaches_waypoints(tmp_path: Path) -> None:
    config = ControllerConfig.model_validate(
        {
            **CONTROLLER,
            "tasks": [{"type": "posture", "stiffness": 40.0}],
            "plugins": [
                {
                    "type": "posture_sequence",
                    "waypoints": [
                        {"at": 0.0, "target": {"LShoulderPitch": 0.4}},
                        {"at": 2.0, "target": {"LShoulderPitch": -0.4}},
                    ],
                }
            ],
        }
    )
    ctrl = Controller(config, robot=robot("pepper"), log_path=str(tmp_path / "log.parquet"))
    ctrl.run(4.0)
    table = pq.read_table(tmp_path / "log.parquet")
    t = np.asarray(table["t"])
    q = np.asarray(table["q_d.LShoulderPitch"])
    assert abs(q[np.searchsorted(t, 1.9)] - 0.4) < 0.01
    assert abs(q[-1] + 0.4) < 0.01
    assert table.num_rows == round(4.0 / 0.012)
    assert table.schema.metadata[b"robot"] == b"pepper"


@pytest.mark.parametrize("loop", [False, True])
def test_posture_sequence_interpolates_the_reference_linearly(loop: bool) -> None:
    """interpolate: the reference the posture task tracks ramps from each waypoint's value to the next's,
    reaching it at its time; joints the next waypoint does not name keep theirs; with loop, every
    period ramps again from where the last one ended."""
    waypoints = [
        {"at": 0.0, "target": {"LShoulderPitch": 0.4, "LElbowRoll": -0.5}},
        {"at": 1.2, "target": {"LShoulderPitch": -0.4}},
        {"at": 1.8, "target": {"LShoulderPitch": 0.1}},
    ]
    plugin = {"type": "posture_sequence", "waypoints": waypoints, "interpolate": True}
    if loop:
        plugin |= {"loop": True, "period": 2.4}
    config = ControllerConfig.model_validate(
        {**CONTROLLER, "tasks": [{"type": "posture", "stiffness": 100.0}], "plugins": [plugin]}
    )
    ctrl = Controller(config, robot=robot("pepper"))
    task = ctrl.tasks["posture"]
    pitch, elbow = (ctrl.robot.joint_index(j) for j in ("LShoulderPitch", "LElbowRoll"))
    ctrl.start()
    times, pitches, elbows, q_d = [], [], [], []
    for _ in range(round(4.0 / ctrl.dt)):
        times.append(ctrl.time)
        ctrl.step()
        pitches.append(task.target[pitch])
        elbows.append(task.target[elbow])
        q_d.append(ctrl.q_d[pitch])
    ctrl.stop()
    t = np.asarray(times)
    phase = t - 2.4 * np.floor((t + 1e-9) / 2.4) if loop else t
    ramp = np.interp(phase, [0.0, 1.2, 1.8], [0.4, -0.4, 0.1])
    if not loop:  # from 1.8 s on, the last waypoint's value is held
        ramp[t >= 1.8] = 0.1
    else:  # each period restarts at the first waypoint (a step back to 0.4, set at its time 0)
        ramp[phase >= 1.8] = 0.1
    assert np.allclose(pitches, ramp, atol=1e-9, rtol=0)
    assert np.allclose(elbows, -0.5)
    speed = np.diff(q_d) / ctrl.dt  # the arm follows the ramp at its speed, 0.8 / 1.2 s, once in step
    assert np.median(speed[(t[1:] > 0.8) & (t[1:] < 1.2)]) == pytest.approx(-0.8 / 1.2, rel=0.05)


def test_unknown_joint_in_a_waypoint_is_named_where_it_is() -> None:
    from taskqp.errors import ConfigError

    waypoints = [{"at": 0.5, "target": {"LShoulderPitch": 0.1}}, {"at": 0.2, "target": {"Nope": 0.1}}]
    config = ControllerConfig.model_validate(
        {
            **CONTROLLER,
            "tasks": [{"type": "posture", "stiffness": 40.0}],
            "plugins": [{"type": "posture_sequence", "waypoints": waypoints, "interpolate": True}],
        }
    )
    with pytest.raises(ConfigError, match=r"plugins\[0\]\.waypoints\[1\]\.target\.Nope"):
        Controller(config, robot=robot("pepper"))


def test_unknown_task_in_plugin_is_a_config_error() -> None:
    from taskqp.errors import ConfigError

    config = ControllerConfig.model_validate(
        {
            **CONTROLLER,
            "tasks": [{"type": "posture", "stiffness": 40.0}],
            "plugins": [{"type": "random_posture", "task": "nope"}],
        }
    )
    with pytest.raises(ConfigError, match=r"plugins\[0\]\.task: no posture task named 'nope'"):
        Controller(config, robot=robot("pepper"))


def test_datastore_is_typed() -> None:
    store = DataStore()
    store.make("observer.residual", np.zeros(3))
    with pytest.raises(TaskqpError, match="already exists"):
        store.make("observer.residual", np.zeros(3))
    with pytest.raises(TaskqpError, match="holds ndarray, got float"):
        store.set("observer.residual", 1.0)
    with pytest.raises(TaskqpError, match="does not exist"):
        store.get("nope", float)
    assert store.get("observer.residual", np.ndarray).shape == (3,)
