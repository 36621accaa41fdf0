"""The CUSUM test (``contact_observer.sequential``) against the threshold alone, in the real loop: the
MuJoCo robot process over Zenoh, the shipped ``xgboost+history`` models, a held push from the
simulator's scenario, flags read from the log."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from taskqp.experiment.config import ExperimentConfig
from taskqp.experiment.runner import read_log, run_experiment

ARM = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"]
DELTA_DEG = 2.0
PUSH = {"link": "l_wrist", "point": [0, 0, 0], "force": [0, 0, -4.0], "onset": 1.5, "duration": 1.0}  # N, s
OBSERVER = {"type": "contact_observer", "models": "pepper", "kind": "xgboost+history", "delta_deg": DELTA_DEG}


def test_a_held_push_below_delta_is_flagged_by_the_cusum_test_alone(tmp_path: Path) -> None:
    """4 N down on the still arm's wrist for 1 s keeps |r| below δ = 2° on every joint: the threshold
    alone never flags; the CUSUM test (the experiments' setting: defaults, median of 3) flags during
    the push and not before it."""
    (tmp_path / "scenario.yaml").write_text(yaml.safe_dump({"touches": [PUSH]}))
    data = {
        "duration": 3.0,
        "scenario": "scenario.yaml",
        "controller": {
            "robot": "pepper",
            "timestep": 0.012,
            "interface": {"type": "zenoh"},
            "tasks": [{"type": "posture", "stiffness": 10.0}],
            "constraints": [{"type": "joint_limits"}],
        },
        "cases": [{"name": "hold"}],
        "conditions": [
            {"name": "threshold", "plugins": [OBSERVER]},
            {"name": "cusum", "plugins": [{**OBSERVER, "sequential": {}, "median_window": 3}]},
        ],
    }
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(data))
    document = run_experiment(ExperimentConfig.load(tmp_path / "exp.yaml"), 1, tmp_path / "out")
    logs = {run["condition"]: read_log(Path(run["log"])) for run in document["runs"]}
    t = np.asarray(logs["cusum"]["t"])
    pushed = (t >= PUSH["onset"]) & (t < PUSH["onset"] + PUSH["duration"])
    flags = {
        name: np.any(np.stack([np.asarray(log[f"contact_observer.contact.{j}"]) > 0.5 for j in ARM]), axis=0)
        for name, log in logs.items()
    }
    residual = np.stack([np.asarray(logs["threshold"][f"contact_observer.r.{j}"]) for j in ARM])
    assert np.degrees(np.abs(residual[:, pushed]).max()) < DELTA_DEG  # the push is below δ throughout
    assert np.any(
        np.asarray(logs["threshold"]["interface.truth.external.l_wrist"])[pushed] > 3.9
    )  # it pressed
    assert not flags["threshold"].any()
    assert flags["cusum"][pushed].any()
    assert not flags["cusum"][t < PUSH["onset"]].any()
    evidence = np.stack([np.asarray(logs["cusum"][f"contact_observer.evidence.{j}"]) for j in ARM])
    assert evidence[:, pushed].max() > 1.0 and evidence[:, t < PUSH["onset"]].max() < 1.0
