"""Every experiment YAML shipped in etc/experiments validates before any robot process starts: its
controller, each task, constraint and plugin entry of every case and condition, and its scene."""

from __future__ import annotations

from pathlib import Path

import pytest

from taskqp.experiment.config import ExperimentConfig

SHIPPED = sorted(Path("etc/experiments").glob("*.yaml"))


def test_the_shipped_experiments_are_found() -> None:
    assert {"stop_on_contact", "approach_speed", "guided_compliance"} <= {p.stem for p in SHIPPED}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_experiment_validates(path: Path) -> None:
    exp = ExperimentConfig.load(path)
    exp.check()
    for case in range(len(exp.cases)):
        for condition in range(len(exp.conditions)):
            config = exp.controller_config(case, condition, seed=0, endpoint="tcp/127.0.0.1:7447")
            assert config.duration == exp.duration
