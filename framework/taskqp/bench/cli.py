"""``taskqp bench [--quick] [--out DIR] [--docs FILE]``: run everything, write DIR/bench.json.

Besides bench.json, DIR holds each case's per-step samples (``samples/CASE.npz``: ``step_us``,
``floor_us`` and one array per stage) and the controller's own Parquet log (``logs/CASE.parquet``).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from taskqp.errors import ConfigError

QUICK_STEPS, FULL_STEPS = 300, 5000
BACKEND_CASES = ("pepper_full", "panda_posture_se3_limits", "talos_posture_se3_limits")


def add_command(subparsers: Any) -> None:
    """Registered under ``taskqp.commands``."""
    bench = subparsers.add_parser(
        "bench", help="benchmark the control step against the raw floor, QP backends, TSID and pink"
    )
    bench.add_argument("--quick", action="store_true", help=f"{QUICK_STEPS} steps per case (< 3 min)")
    bench.add_argument(
        "--out", default="out/bench", help="folder for bench.json and logs (default out/bench)"
    )
    bench.add_argument(
        "--steps", type=int, help=f"steps per case (default {FULL_STEPS}, --quick {QUICK_STEPS})"
    )
    bench.add_argument("--cases", help="comma-separated case names or glob patterns (default: all)")
    bench.add_argument("--no-peers", action="store_true", help="skip TSID and pink")
    bench.add_argument("--no-link", action="store_true", help="skip the Zenoh robot link")
    bench.add_argument(
        "--observer-models",
        metavar="DIR",
        help="trained observer models for pepper_full (default: raw observer)",
    )
    bench.add_argument("--docs", help="also write this markdown file (docs/performance.md) and its plots")
    bench.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    steps = args.steps or (QUICK_STEPS if args.quick else FULL_STEPS)
    if steps < 10:
        raise ConfigError("--steps must be at least 10")
    report = run_bench(
        Path(args.out),
        steps=steps,
        quick=args.quick,
        patterns=args.cases.split(",") if args.cases else None,
        peers=not args.no_peers,
        link=not args.no_link,
        observer_models=args.observer_models,
    )
    if args.docs:
        from taskqp.bench.report import write_docs

        write_docs(report, Path(args.docs))
    return 0


def _stats(samples: np.ndarray) -> dict[str, float]:
    return {
        "median_us": float(np.median(samples)),
        "p99_us": float(np.percentile(samples, 99)),
        "max_us": float(np.max(samples)),
    }


def _say(text: str) -> None:
    print(text, flush=True)


def run_bench(
    out: Path,
    *,
    steps: int,
    quick: bool = False,
    patterns: list[str] | None = None,
    peers: bool = True,
    link: bool = True,
    observer_models: str | None = None,
) -> dict[str, Any]:
    """Measure every selected case, its floor, backends and peers; write ``out/bench.json``."""
    from taskqp.bench.backends import measure_backends
    from taskqp.bench.cases import all_cases, run_case
    from taskqp.bench.report import machine

    cases = all_cases()
    if patterns:
        cases = [c for c in cases if any(fnmatch.fnmatch(c.name, p.strip()) for p in patterns)]
        if not cases:
            raise ConfigError(f"--cases {','.join(patterns)}: no such case (see `taskqp bench --help`)")
    out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {
        "machine": machine(),
        "settings": {"steps": steps, "quick": quick, "observer_models": observer_models},
        "cases": {},
        "backends": {},
        "peers": {"tsid": {}, "pink": {}},
        "link": None,
    }
    tsid_python = None
    if peers and any(c.peers for c in cases):
        from taskqp.bench.peers import tsid_venv

        try:
            tsid_python = tsid_venv()
        except Exception as exc:  # pip or venv failed: reported, the rest still runs
            report["peers"]["tsid"] = {c.name: {"error": f"no TSID venv: {exc}"} for c in cases if c.peers}
    started = time.perf_counter()
    for case in cases:
        run = run_case(case, steps, out, observer_models=observer_models)
        floor = run.floor
        step = _stats(run.step_us)
        entry = {
            **step,
            "floor_median_us": float(np.median(floor.step_us)),
            "floor_p99_us": float(np.percentile(floor.step_us, 99)),
            "ratio": step["median_us"] / float(np.median(floor.step_us)),
            "stages": {s: _stats(t) for s, t in run.stages_us.items()},
            "floor_stages": {s: float(np.median(t)) for s, t in floor.stages_us.items()},
            "robot": case.robot,
            "dof": run.robot.nv,
            "pairs": len(run.robot.collision_pairs) if case.pairs else 0,
            "task": case.task,
            "timestep": case.timestep,
            "steps": steps,
            "backend": run.config.solver.backend,
            "plugins": [p for p in case.plugins if p not in run.missing_plugins],
            "missing_plugins": run.missing_plugins,
            "solver_failures": run.solver_failures,
            "hand_error_m": run.hand_error_m,
            "solution_gap": floor.solution_gap,
        }
        report["cases"][case.name] = entry
        samples = out / "samples"
        samples.mkdir(exist_ok=True)
        arrays = {"step_us": run.step_us, "floor_us": floor.step_us, **run.stages_us}
        np.savez(samples / f"{case.name}.npz", **arrays)  # type: ignore[arg-type]
        _say(
            f"{case.name:36s} step {step['median_us']:7.1f} / {step['p99_us']:7.1f} µs   "
            f"floor {entry['floor_median_us']:6.1f}   ratio {entry['ratio']:5.2f}"
        )
        if case.name in BACKEND_CASES:
            report["backends"][case.name] = measure_backends(run)
        if peers and case.peers:
            from taskqp.bench.peers import run_pink, run_tsid

            pink = run_pink(case, run.robot, run.config, steps)
            report["peers"]["pink"][case.name] = pink
            if tsid_python is not None:
                report["peers"]["tsid"][case.name] = run_tsid(case, run.robot, run.config, steps, tsid_python)
            for name in ("tsid", "pink"):
                r = report["peers"][name].get(case.name, {})
                _say(
                    f"  {name:6s} "
                    + (r["error"] if "error" in r else f"{r['median_us']:7.1f} / {r['p99_us']:7.1f} µs")
                )
    if link:
        from taskqp.bench.link import measure_link

        report["link"] = measure_link(steps)
        _say(f"link: {report['link']}")
    report["settings"]["load_average_end"] = list(os.getloadavg())
    report["settings"]["seconds"] = time.perf_counter() - started
    (out / "bench.json").write_text(json.dumps(report, indent=2))
    _say(f"wrote {out / 'bench.json'}")
    return report
