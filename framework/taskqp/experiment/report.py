"""Run an experiment with signal handling, then draw one comparison figure per case (seed 0)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from taskqp.experiment.config import ExperimentConfig
from taskqp.experiment.figures import comparison
from taskqp.experiment.runner import Interrupted, read_log, run_experiment, slug
from taskqp.stopping import stop_on_signals


def run_and_report(exp: ExperimentConfig, seeds: int, out: Path, record: str | None = None) -> Any:
    """The metrics document, or None when interrupted (what was logged is kept)."""
    with stop_on_signals() as stop_requested:
        try:
            document = run_experiment(exp, seeds, out, stop_requested, record)
        except Interrupted:
            print("taskqp experiment: interrupted; robot process stopped", file=sys.stderr)
            return None
    for case in exp.cases:
        logs = {
            r["condition"]: read_log(Path(r["log"]))
            for r in document["runs"]
            if r["seed"] == 0 and r["case"] == case.name
        }
        title = f"{exp.source.stem if exp.source else 'experiment'}: {case.name} (seed 0)"
        comparison(logs, exp.figure_joint, exp.observer, out / f"{slug(case.name)}.png", title)
    return document


def figures(out: Path) -> list[Path]:
    return sorted(out.glob("*.png"))
