"""Run an experiment: every (seed, case, condition) over Zenoh against its own robot process, then the
metrics of each run from its log, aggregated over seeds, written to ``OUT/metrics.json``."""

from __future__ import annotations

import json
import math
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from taskqp.errors import InterfaceError, TaskqpError
from taskqp.experiment.child import start_robot_process, stop_robot_process
from taskqp.experiment.config import ExperimentConfig
from taskqp.experiment.metrics import (
    PushSpec,
    Settings,
    contact_metrics,
    false_detections,
    push_metrics,
    release_metrics,
)
from taskqp.sim.scenario import Scenario
from taskqp.zenoh_config import free_loopback_port

# Weights when pooling seeds: a rate's events over its exposure.
POOLED = {
    "detected_share": "pushes",
    "false_per_min": "free_minutes",
    "detected_of_reachable": "reachable_pushes",
}


class Interrupted(TaskqpError):
    """A stop was requested (Ctrl+C, SIGTERM) during a run."""


def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "run"


@dataclass(frozen=True)
class Run:
    seed: int
    case: int
    condition: int
    folder: Path

    @property
    def log(self) -> Path:
        return self.folder / "log.parquet"


def plan(exp: ExperimentConfig, seeds: int, out: Path) -> list[Run]:
    runs = []
    for seed in range(seeds):
        for i, case in enumerate(exp.cases):
            for j, condition in enumerate(exp.conditions):
                folder = out / f"seed-{seed}"
                if len(exp.cases) > 1:
                    folder /= slug(case.name)
                runs.append(Run(seed, i, j, folder / slug(condition.name)))
    return runs


def scenario_of(exp: ExperimentConfig, seed: int) -> Scenario:
    scene = exp.scene()
    pushes = exp.pushes.touches(seed, exp.duration) if exp.pushes else []
    return scene.model_copy(update={"touches": [*scene.touches, *pushes], "source": None})


def execute(
    exp: ExperimentConfig, run: Run, should_stop: Callable[[], bool], record: str | None = None
) -> Scenario:
    """One run: the scenario file, the robot process (output in robot.log), the controller, the log."""
    from taskqp.controller import Controller

    run.folder.mkdir(parents=True, exist_ok=True)
    scenario = scenario_of(exp, run.seed)
    scenario_file = run.folder / "scenario.yaml"
    scenario_file.write_text(yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False))
    port = free_loopback_port()
    config = exp.controller_config(run.case, run.condition, run.seed, f"tcp/127.0.0.1:{port}")
    with (run.folder / "robot.log").open("wb") as output:
        video = ("--record", record) if record else ()
        robot = start_robot_process(
            port, run.seed, "--scenario", str(scenario_file), *video, stdout=output, stderr=output
        )
        try:
            controller = Controller(config, file=exp.file, log_path=str(run.log))
            steps = controller.run(should_stop=lambda: should_stop() or robot.poll() is not None)
        except InterfaceError:
            if robot.poll() is not None:
                raise InterfaceError(
                    f"the robot process exited with code {robot.returncode} (see {run.folder / 'robot.log'})"
                ) from None
            raise
        finally:
            stop_robot_process(robot)
    if should_stop():
        raise Interrupted("interrupted; robot process stopped")
    if steps < round(exp.duration / controller.dt):
        raise InterfaceError(f"the robot process exited early (see {run.folder / 'robot.log'})")
    return scenario


def read_log(path: Path) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    return {name: table[name].to_numpy() for name in table.column_names}


def measure(exp: ExperimentConfig, log: dict[str, np.ndarray], scenario: Scenario) -> dict[str, float]:
    """Every metric of one run (NaN where it does not apply)."""
    from taskqp.experiment.kinematics import push_kinematics, robot_model
    from taskqp.sim.cli import default_sim_config
    from taskqp.sim.config import SimConfig

    m = exp.metrics
    settings = Settings(exp.monitored, exp.observer, m.warmup, m.late, m.settle, m.torque_floor)
    robot = robot_model(exp.controller["robot"])
    effort = np.array([robot.limits.effort[robot.joint_index(j)] for j in exp.monitored])
    metrics = contact_metrics(log, settings, effort)
    metrics.update(release_metrics(log, exp.monitored))
    pushes = [
        PushSpec(
            touch.link,
            touch.point,
            tuple(np.asarray(touch.force) / np.linalg.norm(touch.force)),
            touch.onset,
            touch.end,
        )
        for touch in sorted(scenario.touches, key=lambda touch: touch.onset)
    ]
    if pushes:
        torque, travel = push_kinematics(robot, log, pushes, exp.monitored)
        sim = SimConfig.load(default_sim_config(exp.controller["robot"]))
        compliance = np.array([1.0 / sim.actuators.for_joint(j).kp for j in exp.monitored])  # rad/(N·m)
        metrics.update(push_metrics(log, settings, pushes, torque, travel, compliance))
    elif f"{exp.observer}.contact.{exp.monitored[0]}" in log:  # no push: what push-free motion tells
        metrics.update(false_detections(log, settings))
    return metrics


def aggregate(values: list[dict[str, float]]) -> dict[str, float]:
    """Mean over seeds; the rates in POOLED are pooled (their events over their exposure)."""
    out: dict[str, float] = {}
    for key in values[0]:
        column = [v[key] for v in values if not math.isnan(v[key])]
        out[key] = float(np.mean(column)) if column else math.nan
        out[f"{key}.max"] = float(np.max(column)) if column else math.nan
    for key, weight in POOLED.items():
        if key in out:
            pairs = [(v[key], v[weight]) for v in values if not math.isnan(v[key])]
            total = sum(w for _, w in pairs)
            out[key] = sum(x * w for x, w in pairs) / total if total > 0 else math.nan
    return out


def run_experiment(
    exp: ExperimentConfig,
    seeds: int,
    out: Path,
    should_stop: Callable[[], bool] = lambda: False,
    record: str | None = None,
) -> dict[str, Any]:
    """All runs, their metrics, ``OUT/metrics.json``; prints one line per run to stderr."""
    exp.check()
    out.mkdir(parents=True, exist_ok=True)
    runs = plan(exp, seeds, out)
    results: list[dict[str, Any]] = []
    started = time.perf_counter()
    for n, run in enumerate(runs):
        t0 = time.perf_counter()
        scenario = execute(exp, run, should_stop, record if n == 0 else None)
        metrics = measure(exp, read_log(run.log), scenario)
        case, condition = exp.cases[run.case].name, exp.conditions[run.condition].name
        results.append(
            {"seed": run.seed, "case": case, "condition": condition, "log": str(run.log), "metrics": metrics}
        )
        print(
            f"[{n + 1}/{len(runs)}] seed {run.seed} {case} / {condition}: {time.perf_counter() - t0:.1f} s",
            file=sys.stderr,
        )
    summary = {
        case.name: {
            condition.name: aggregate(
                [r["metrics"] for r in results if r["case"] == case.name and r["condition"] == condition.name]
            )
            for condition in exp.conditions
        }
        for case in exp.cases
    }
    document = {
        "experiment": exp.file,
        "description": exp.description,
        "seeds": seeds,
        "duration_s": exp.duration,
        "wall_s": time.perf_counter() - started,
        "runs": results,
        "aggregate": summary,
    }
    (out / "metrics.json").write_text(json.dumps(finite(document), indent=1, allow_nan=False))
    return document


def finite(value: Any) -> Any:
    """NaN (a metric that does not apply) as JSON null."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [finite(v) for v in value]
    return value
