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


def test_posture_sequence_contract() -> None:
    check_plugin(
        "posture_sequence",
        {
            "waypoints": [
                {"at": 0.0, "target": {"LShoulderPitch": 0.2}},
                {"at": 0.3, "target": {"LShoulderPitch": -0.2}},
            ]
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
