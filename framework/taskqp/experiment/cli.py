"""``taskqp experiment NAME [--seeds N] [--out DIR]`` (registered under ``taskqp.commands``)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from taskqp.errors import ConfigError

# Columns of the printed table: metric → (header, format, scale)
COLUMNS: dict[str, tuple[str, str, float]] = {
    "first_contact_s": ("first contact [s]", ".2f", 1.0),
    "detection_delay_ms": ("detection delay [ms]", ".0f", 1.0),
    "detection_delay_ms.max": ("worst delay [ms]", ".0f", 1.0),
    "peak_delay_ms": ("contact to peak force [ms]", ".0f", 1.0),
    "saturation_delay_ms": ("contact to actuator saturation [ms]", ".0f", 1.0),
    "travel_after_detection_deg": ("q_d travel after detection [°]", ".1f", 1.0),
    "detections_before_contact": ("detections before contact", ".1f", 1.0),
    "peak_contact_N": ("peak contact [N]", ".1f", 1.0),
    "final_contact_N": ("final contact [N]", ".1f", 1.0),
    "contact_impulse_Ns": ("contact impulse [N·s]", ".2f", 1.0),
    "pushes": ("pushes", ".1f", 1.0),
    "detected_share": ("detected [%]", ".1f", 100.0),
    "free_minutes": ("push-free motion [min]", ".2f", 1.0),
    "false_detections": ("false detections", ".1f", 1.0),
    "false_per_min": ("false / min", ".2f", 1.0),
    "reachable_pushes": ("pushes within reach", ".1f", 1.0),
    "detected_of_reachable": ("detected within reach [%]", ".1f", 100.0),
    "direction_correct": ("direction correct [%]", ".1f", 100.0),
    "push_impulse_Ns": ("push impulse [N·s]", ".2f", 1.0),
    "peak_push_N": ("peak push [N]", ".1f", 1.0),
    "displacement_mm": ("displacement along push [mm]", ".1f", 1.0),
    "releases": ("releases", ".0f", 1.0),
    "release_qddot_peak": ("peak q̈_d at release [rad/s²]", ".2f", 1.0),
    "release_jump": ("peak Δq̈_d per step at release [rad/s²]", ".2f", 1.0),
    "release_qdot_peak": ("peak q̇_d at release [rad/s]", ".2f", 1.0),
}


def experiments_dir() -> Path:
    from taskqp.sim.cli import etc_dir

    return etc_dir() / "experiments"


def resolve(name: str) -> Path:
    """An experiment YAML path, or the name of one in etc/experiments/."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return path
    candidate = experiments_dir() / f"{name}.yaml"
    if not candidate.is_file():
        known = sorted(p.stem for p in experiments_dir().glob("*.yaml"))
        raise ConfigError(f"no experiment named {name!r} (known: {', '.join(known)}; or give a YAML path)")
    return candidate


def markdown_table(document: dict[str, Any], metrics: list[str]) -> str:
    """Aggregated metrics, one row per (case, condition)."""
    keys = [m for m in metrics if m in COLUMNS] or list(COLUMNS)
    header = ["case", "condition", *(COLUMNS[k][0] for k in keys)]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for case, conditions in document["aggregate"].items():
        for condition, values in conditions.items():
            cells = [case, condition]
            for key in keys:
                _, fmt, scale = COLUMNS[key]
                value = values.get(key, math.nan)
                cells.append("–" if value is None or math.isnan(value) else format(value * scale, fmt))
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def add_command(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "experiment", help="run one of the paper's experiments over Zenoh and measure it from truth"
    )
    add_arguments(parser)
    parser.set_defaults(func=run)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help="stop_on_contact, guided_compliance, or an experiment YAML path")
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0..N−1 (default 1)")
    parser.add_argument("--out", help="output folder (default out/experiments/NAME)")
    parser.add_argument("--duration", type=float, help="s of robot time per run (default: the YAML's)")
    parser.add_argument("--record", metavar="FILE.mp4", help="also record a video of the first run")


def run(args: argparse.Namespace) -> int:
    from taskqp.experiment.config import ExperimentConfig
    from taskqp.experiment.report import figures, run_and_report

    path = resolve(args.name)
    exp = ExperimentConfig.load(path)
    if args.seeds < 1:
        raise ConfigError(f"--seeds must be at least 1, got {args.seeds}")
    if args.duration is not None:
        exp = exp.model_copy(update={"duration": args.duration})
    out = Path(args.out) if args.out else Path("out/experiments") / path.stem
    document = run_and_report(exp, args.seeds, out, record=args.record)
    if document is None:
        return 130
    print(markdown_table(document, exp.table))
    print(f"\nmetrics: {out / 'metrics.json'}")
    for figure in figures(out):
        print(f"figure: {figure}")
    return 0
