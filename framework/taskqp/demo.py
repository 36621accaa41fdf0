"""``taskqp demo``: the paper's experiments end to end — the simulated Pepper as a child process over
Zenoh, the contact observer and the compliance law — printing the measured table, writing the logs,
the figures and, where rendering works, a video of the first run.

By default the second experiment (guided by touch, 30 s per condition); ``--experiment stop_on_contact``
for the first. The observer is the learned one shipped with taskqp (``models: pepper``); ``--retrain``
first collects free motion on the simulator and trains the paper's models afresh into ``OUT/retrain``
(``taskqp observer collect`` and ``train``, with their progress output), then runs with those. Whatever
happens (end, error, Ctrl+C, SIGTERM), each robot process is stopped and waited
for before the demo returns; what was logged is kept.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

DEFAULT_DURATION = {"guided_compliance": 30.0}  # s per run; others: the experiment's own


def add_command(subparsers: Any) -> None:
    """``taskqp demo``: registered under ``taskqp.commands``."""
    demo = subparsers.add_parser(
        "demo", help="the paper's experiments end to end on the simulated Pepper: table, figures, log, video"
    )
    demo.add_argument(
        "--experiment",
        default="guided_compliance",
        help="guided_compliance (default), stop_on_contact, or an experiment YAML",
    )
    demo.add_argument("--out", default="out/demo", help="folder for logs, figures, video (default out/demo)")
    demo.add_argument("--duration", type=float, help="s of robot time per run (guided_compliance: 30)")
    demo.add_argument("--seeds", type=int, default=1, help="seeds 0..N−1 (default 1)")
    demo.add_argument("--no-video", action="store_true", help="do not record the first run")
    demo.add_argument(
        "--retrain",
        action="store_true",
        help="collect free motion and train the observer afresh into OUT/retrain, then use those models",
    )
    demo.add_argument(
        "--retrain-duration", type=float, default=240.0, help="s of robot time collected (default 240)"
    )
    demo.add_argument("--workers", type=int, default=2, help="robot processes collecting (default 2)")
    demo.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from taskqp.errors import ConfigError
    from taskqp.experiment.cli import markdown_table, resolve
    from taskqp.experiment.config import ExperimentConfig
    from taskqp.experiment.report import figures, run_and_report

    path = resolve(args.experiment)
    exp = ExperimentConfig.load(path)
    if args.seeds < 1:
        raise ConfigError(f"--seeds must be at least 1, got {args.seeds}")
    duration = args.duration or DEFAULT_DURATION.get(path.stem)
    if duration is not None:
        exp = exp.model_copy(update={"duration": duration})
    out = Path(args.out)
    if args.retrain:
        trained = retrain(out / "retrain", args.retrain_duration, args.workers, model_families(exp))
        exp = exp.model_copy(
            update={k: _with_models(getattr(exp, k), trained) for k in ("cases", "conditions")}
        )
        print(f"taskqp demo: observer: {trained}")
    video = None if args.no_video else str((out / "video.mp4").resolve())
    started = time.perf_counter()
    document = run_and_report(exp, args.seeds, out, record=video)
    if document is None:
        print("taskqp demo: interrupted; robot process stopped", file=sys.stderr)
        return 130
    runs = len(document["runs"])
    print(
        f"taskqp demo: {path.stem}, {runs} runs of {exp.duration:.0f} s robot time over Zenoh "
        f"in {time.perf_counter() - started:.0f} s\n"
    )
    print(markdown_table(document, exp.table))
    print(f"\nmetrics: {out / 'metrics.json'}")
    for figure in figures(out):
        print(f"figure: {figure}")
    print(f"logs: {out}/seed-*/…/log.parquet (taskqp plot LOG 'contact_observer.r.*')")
    if video and Path(video).is_file():
        print(f"video: {video}")
    elif video:
        first = Path(document["runs"][0]["log"]).parent / "robot.log"
        reason = [line for line in first.read_text(errors="replace").splitlines() if "not recording" in line]
        print(f"video: not recorded ({reason[0].split(': ', 1)[-1] if reason else f'see {first}'})")
    return 0


def model_families(exp: Any) -> list[str]:
    """The model families the experiment's observers load from model files (``models:`` set)."""
    plugins = [p for v in (*exp.cases, *exp.conditions) for p in v.plugins]
    observers = [p for p in plugins if p.get("type") == "contact_observer" and p.get("models")]
    kinds = [p.get("kind", "xgboost") for p in observers]
    return list(dict.fromkeys(kinds))


def retrain(root: Path, duration: float, workers: int, families: list[str]) -> Path:
    """Collect ``duration`` s of free motion with ``workers`` robots and train the paper's models (and
    the other ``families``) on it, through the ``taskqp observer`` commands; returns the model
    directory."""
    import subprocess

    from taskqp.errors import ConfigError

    if root.exists():
        raise ConfigError(f"{root} exists: remove it or choose another --out")
    data, trained = root / "data", root / "models"
    observer = [sys.executable, "-m", "taskqp.cli", "observer"]
    train = ["--families", *dict.fromkeys(["xgboost", *families])]  # the paper's, and what is used
    steps = [
        [*observer, "collect", "--out", str(data), "--duration", str(duration), "--workers", str(workers)],
        [*observer, "train", str(data), "--out", str(trained), "--paper-defaults", "--no-figures", *train],
    ]
    for step in steps:
        code = subprocess.run(step).returncode  # progress bar and lines go straight to the terminal
        if code != 0:
            raise ConfigError(f"`taskqp observer {step[4]}` failed (exit {code}); see its output above")
    return trained


def _with_models(variants: list[Any], trained: Path) -> list[Any]:
    """The variants with every ``contact_observer`` that uses the shipped models pointed at ``trained``."""
    out = []
    for v in variants:
        plugins = [
            p | {"models": str(trained)} if p.get("type") == "contact_observer" and p.get("models") else p
            for p in v.plugins
        ]
        out.append(v.model_copy(update={"plugins": plugins}))
    return out
