"""Choose the contact observer's CUSUM defaults (``sequential``), as docs/observer.md reports.

Runs ``threshold_calibration``'s motion (no pushes; false alarms) and ``guided_compliance``'s stiff
arm (pushes; the observer cannot act on them) with the shipped ``xgboost+history`` observer at a tiny
δ, so that every logged threshold is κ · spread, then replays the CUSUM test offline over a grid: the
variant detecting most pushes on the tuning seeds with at most ``--max-false`` alarms a minute, then
its share on the reported seeds (those docs/experiments.md uses). Every variant sees the same r.

    python scripts/tune_sequential.py --out out/tune_sequential      # ~5 min on 2 cores
    python scripts/tune_sequential.py --out out/tune_sequential --reuse --median-window 3
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path
from typing import Any

import numpy as np

from taskqp.experiment.cli import resolve
from taskqp.experiment.config import ExperimentConfig
from taskqp.experiment.metrics import PushSpec, Settings, false_detections, windows
from taskqp.experiment.runner import read_log, run_experiment
from taskqp.sim.scenario import Scenario
from taskqp_plugins.observer import models, shipped

JOINTS = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"]
TINY_DEG = 0.01  # δ of the recording runs: below every κ · spread, so the logged threshold is κ · spread
WARMUP, LATE = 0.5, 0.1  # s, as the experiments' metrics (Settings)


def record(name: str, condition: str, seeds: int, out: Path) -> list[Path]:
    """Run ``name``'s first case with one observer-only condition; the run folders, by seed."""
    exp = ExperimentConfig.load(resolve(name))
    observer = {
        "type": "contact_observer",
        "models": "pepper",
        "kind": "xgboost+history",
        "delta_deg": TINY_DEG,
    }
    only = exp.conditions[0].model_copy(update={"name": condition, "plugins": [observer]})
    exp = exp.model_copy(update={"conditions": [only], "cases": exp.cases[:1]})
    document = run_experiment(exp, seeds, out)
    return [Path(run["log"]).parent for run in document["runs"]]


def load(folder: Path, kappa: float, median: int) -> dict[str, Any]:
    """A recorded run; r as the plugin publishes it with ``median_window`` = ``median``."""
    log = dict(read_log(folder / "log.parquet"))
    scenario = Scenario.load(folder / "scenario.yaml")
    pushes = [PushSpec(t.link, t.point, (0, 0, 1), t.onset, t.end) for t in scenario.touches]
    r = np.stack([np.asarray(log[f"contact_observer.r.{j}"], dtype=float) for j in JOINTS], 1)
    if median > 1:
        r = np.stack([np.median(r[max(0, k - median + 1) : k + 1], axis=0) for k in range(len(r))])
    return {
        "log": log,
        "t": np.asarray(log["t"], dtype=float),
        "r": r,
        "spread": np.stack([np.asarray(log[f"contact_observer.delta.{j}"], dtype=float) for j in JOINTS], 1)
        / kappa,
        "held_off": np.asarray(log["contact_observer.held_off"]) > 0.5,
        "windows": windows(log, sorted(pushes, key=lambda p: p.onset)),
    }


def flags(
    run: dict[str, Any], kappa: float, delta: float, test: tuple[float, float, float, bool] | None
) -> np.ndarray:
    """Any joint flagged, per sample: |r| ≥ max(δ, κ · spread), or the CUSUM test (δ_s deg, κ_s, h deg·s,
    pooled: the joints' evidences summed)."""
    r, spread, dt = run["r"], run["spread"], float(run["t"][1] - run["t"][0])
    flagged = np.abs(r) >= np.maximum(np.radians(delta), kappa * spread)
    if test is not None:
        delta_s, kappa_s, h_deg_s, pooled = test
        theta, h = np.maximum(np.radians(delta_s), kappa_s * spread), np.radians(h_deg_s)
        up, down = np.zeros(len(JOINTS)), np.zeros(len(JOINTS))
        for k in range(len(r)):
            up = np.clip(up + (r[k] - theta[k]) * dt, 0.0, 2 * h)
            down = np.clip(down + (-r[k] - theta[k]) * dt, 0.0, 2 * h)
            evidence = np.maximum(up, down) / h
            flagged[k] |= evidence.sum() > 1.0 if pooled else evidence > 1.0
    return np.any(flagged, axis=1) & ~run["held_off"]


def false_per_min(runs: list[dict[str, Any]], *args: Any) -> float:
    events = minutes = 0.0
    for run in runs:
        kept = run["t"] >= WARMUP
        f = flags(run, *args) & kept
        events += np.count_nonzero(f & ~np.concatenate([[False], f[:-1]]))
        minutes += kept.sum() * float(run["t"][1] - run["t"][0]) / 60
    return events / minutes


def push_free_false_per_min(runs: list[dict[str, Any]], *args: Any) -> float:
    """False detections per minute of the push runs' push-free motion, as the experiments count them."""
    events = minutes = 0.0
    for run in runs:
        log = dict(run["log"])
        for j in JOINTS:  # the variant's flags in place of the recording's
            log[f"contact_observer.contact.{j}"] = np.zeros(len(run["t"]))
        log[f"contact_observer.contact.{JOINTS[0]}"] = flags(run, *args).astype(float)
        counted = false_detections(log, Settings(JOINTS), run["windows"])
        events += counted["false_detections"]
        minutes += counted["free_minutes"]
    return events / minutes


def detected(runs: list[dict[str, Any]], *args: Any) -> float:
    hits = total = 0
    for run in runs:
        f, late = flags(run, *args), round(LATE / float(run["t"][1] - run["t"][0]))
        for start, stop in run["windows"]:
            total += 1
            hits += bool(f[start : stop + late].any())
    return hits / total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/tune_sequential"))
    parser.add_argument("--delta", type=float, default=2.0, help="deg: the threshold beside the test")
    parser.add_argument("--calibration-seeds", type=int, default=10)
    parser.add_argument(
        "--report-seeds", type=int, default=5, help="push seeds 0..N−1: reported, not tuned on"
    )
    parser.add_argument("--tuning-seeds", type=int, default=10, help="push seeds after the reported ones")
    parser.add_argument("--max-false", type=float, default=0.5, help="alarms/min on the calibration motion")
    parser.add_argument("--median-window", type=int, default=1, help="the observer's median_window")
    parser.add_argument("--reuse", action="store_true", help="replay the recordings already in --out")
    args = parser.parse_args()
    _, fitted = models.load(models.families(shipped.resolve("pepper"))["xgboost+history"])
    kappa = float(models.spread_k([fitted[j] for j in JOINTS])[0])
    recorded = {
        "calibration": ("threshold_calibration", args.calibration_seeds),
        "pushes": ("guided_compliance", args.report_seeds + args.tuning_seeds),
    }
    runs: dict[str, list[dict[str, Any]]] = {}
    for key, (name, seeds) in recorded.items():
        folders = (
            sorted(
                (p.parent for p in args.out.glob(f"{key}/seed-*/*/log.parquet")),
                key=lambda folder: int(folder.parent.name.removeprefix("seed-")),
            )
            if args.reuse
            else record(name, "record", seeds, args.out / key)
        )
        runs[key] = [load(f, kappa, args.median_window) for f in folders]
    calibration, pushed = runs["calibration"], runs["pushes"]
    report, tune = pushed[: args.report_seeds], pushed[args.report_seeds :]

    def summary(label: str, *variant: Any) -> None:
        print(
            f"{label}: calibration {false_per_min(calibration, *variant):.2f}/min; push-free motion of "
            f"the tuning / reported seeds {push_free_false_per_min(tune, *variant):.2f} / "
            f"{push_free_false_per_min(report, *variant):.2f}/min; "
            f"detected {100 * detected(tune, *variant):.1f} / {100 * detected(report, *variant):.1f} %"
        )

    summary(f"threshold {args.delta}° alone", kappa, args.delta, None)
    # Most pushes detected; ties: fewest false alarms, then the most evidence asked (h), then the
    # highest δ_s: the most conservative of the tied.
    candidates: list[tuple[float, float, float, float, tuple[float, float, float, bool]]] = []
    for test in itertools.product(
        (0.2, 0.3, 0.4, 0.5, 0.7),
        (2.5, 3.5, 5.0, 7.0),
        (0.05, 0.08, 0.1, 0.15, 0.2, 0.3),
        (False, True),
    ):
        rate = false_per_min(calibration, kappa, args.delta, test)
        if rate <= args.max_false:
            share = detected(tune, kappa, args.delta, test)
            print(
                f"  δ_s {test[0]}°, κ_s {test[1]}, h {test[2]} deg·s, pooled {test[3]}: {rate:.2f}/min, "
                f"tuning {100 * share:.1f} %"
            )
            candidates.append((share, -rate, test[2], test[0], test))
    if not candidates:
        raise SystemExit(f"no variant at ≤ {args.max_false} false alarms/min")
    test = max(candidates)[-1]
    summary(
        f"chosen δ_s {test[0]}°, κ_s {test[1]}, h {test[2]} deg·s, pooled {test[3]}", kappa, args.delta, test
    )


if __name__ == "__main__":
    main()
