"""Observer models shipped with the package, named without a path (``models: pepper``).

``pepper/`` was trained by ``taskqp observer train DATA --paper-defaults --families xgboost
xgboost+history linear+xgboost`` on 225,000 rows of free motion collected by ``taskqp observer
collect`` on the default simulator (``etc/sim/pepper.yaml``); its model card records those simulator
parameters under ``dataset.sim``. A change to the simulator's defaults invalidates them: :func:`stale`
names what changed, and ``tests/observer/test_shipped_models.py`` fails until they are retrained (the
command is in :data:`RETRAIN`).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

RETRAIN = (
    "rm -r plugins/taskqp_plugins/observer/shipped/pepper && "
    "taskqp observer collect --scenario train --duration 2700 --workers 2 --out DATA && "
    "taskqp observer train DATA --paper-defaults --families xgboost xgboost+history linear+xgboost "
    "--no-figures --out plugins/taskqp_plugins/observer/shipped/pepper"
)


def root() -> Path:
    return Path(str(resources.files(__name__)))


def names() -> list[str]:
    """The shipped model sets (directories holding a model card)."""
    return sorted(p.name for p in root().iterdir() if (p / "model_card.json").is_file())


def resolve(models: str) -> Path:
    """A shipped set's directory for a bare name (``pepper``), else ``models`` as a path."""
    if "/" not in models and "\\" not in models and models in names():
        return root() / models
    return Path(models)


def sim_parameters(path: str | Path) -> dict[str, Any]:
    """The effective simulator parameters of a simulator YAML, as ``collect`` records them."""
    from taskqp.sim.config import SimConfig

    return SimConfig.load(path).model_dump(mode="json")


def stale(card_dir: str | Path, sim: dict[str, Any]) -> list[str]:
    """Simulator parameters (dotted keys) where ``sim`` differs from what the models were trained on."""
    trained = json.loads((Path(card_dir) / "model_card.json").read_text())["dataset"].get("sim")
    if trained is None:
        return ["(the model card records no simulator parameters)"]
    return _diff(trained, sim, "")


def _diff(a: Any, b: Any, prefix: str) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b)):
            out += _diff(a.get(key, "<missing>"), b.get(key, "<missing>"), f"{prefix}{key}.")
        return out
    return [] if a == b else [f"{prefix[:-1]}: trained {a!r}, now {b!r}"]
