"""The observer models shipped with the package: named without a path, installed as package data, and
still trained on the simulator's current defaults (a change to etc/sim/pepper.yaml that invalidates
them fails here, with the command that retrains them)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import yaml

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp_plugins.observer import models, shipped
from tests.conftest import ROOT

SIM = ROOT / "etc" / "sim" / "pepper.yaml"
PEPPER = shipped.resolve("pepper")


def test_shipped_models_match_the_simulators_current_defaults() -> None:
    changed = shipped.stale(PEPPER, shipped.sim_parameters(SIM))
    assert not changed, (
        f"the shipped observer models ({PEPPER}) were trained on another simulator than {SIM}: "
        f"{'; '.join(changed)}. Retrain them: {shipped.RETRAIN}"
    )


def test_a_changed_simulator_default_is_detected(tmp_path: Path) -> None:
    config = yaml.safe_load(SIM.read_text())
    config["actuators"]["joints"]["LShoulderRoll"]["kp"] += 5.0  # N·m/rad: the arm tracks differently
    modified = tmp_path / "pepper.yaml"
    modified.write_text(yaml.safe_dump(config))
    changed = shipped.stale(PEPPER, shipped.sim_parameters(modified))
    assert len(changed) == 1 and changed[0].startswith("actuators.joints.LShoulderRoll.kp:"), changed
    config = yaml.safe_load(SIM.read_text())
    config["latency_cycles"] = config.get("latency_cycles", 1) + 1
    modified.write_text(yaml.safe_dump(config))
    assert any(
        c.startswith("latency_cycles:") for c in shipped.stale(PEPPER, shipped.sim_parameters(modified))
    )


def test_shipped_families_load_and_the_plugin_names_them_without_a_path() -> None:
    assert shipped.names() == ["pepper"]
    found = models.families(PEPPER)
    assert list(found) == ["xgboost", "linear+xgboost", "xgboost+history"]
    for kind, directory in found.items():
        card, fitted = models.load(directory)
        assert card.dataset.rows == 225_000 and card.dt == 0.012
        assert all(fitted[j].kind == kind for j in card.joints)
    for kind in found:
        config = ControllerConfig.model_validate(
            {
                "robot": "pepper",
                "timestep": 0.012,
                "interface": {"type": "kinematic"},
                "tasks": [{"type": "posture", "stiffness": 20.0}],
                "plugins": [{"type": "contact_observer", "kind": kind, "models": "pepper"}],
            }
        )
        ctrl = Controller(config)
        ctrl.run(0.5)
        expected = ctrl.datastore.get("contact_observer.eps_expected", np.ndarray)
        assert np.all(np.isfinite(expected)) and np.any(expected != 0.0)  # the models predicted ε_exp


def test_every_shipped_file_is_package_data() -> None:
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    package = ROOT / "plugins" / "taskqp_plugins"
    covered = {p for pattern in patterns["taskqp_plugins"] for p in package.glob(pattern)}
    files = {p for p in PEPPER.rglob("*") if p.is_file() and p.suffix != ".py"}
    assert files and files <= covered, sorted(str(p) for p in files - covered)
