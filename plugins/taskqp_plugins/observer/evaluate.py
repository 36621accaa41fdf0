"""``taskqp observer evaluate MODELS --out REPORT``: every method on data the models never saw.

* free motion on new seeds (``--free``) and faster than training (``--fast``): false-positive rate per
  joint and for any joint (the share of samples with an alarm: what a user feels), and false alarms
  per minute (rising edges of the any-joint flag);
* touch scenarios (``--touch``): per push, detected when any monitored joint flags within ``--window``
  of the force onset, the latency to the first flag, and beside each rate its chance level: the same
  test on equally long push-free windows of the same runs; direction accuracy over the flagged
  samples of every push: sign(r) against the sign of the true external joint torque Jᵀf.

Rows are aligned as the dataset is: row k pairs command k with the reading that answers it, and its
truth (push label, τ_ext) is that of the reading's cycle, so a flag on row k is known at the same
cycle the force it reports acted: latencies are row differences × dt.

Writes REPORT/report.md (tables), REPORT/roc.png (detection and chance against free-motion false
positives over δ), REPORT/report.json (the issue's schema, at the first ``--delta``) and
REPORT/report-<δ>deg.json for the others.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from taskqp.errors import ConfigError
from taskqp_plugins.observer import dataset, models
from taskqp_plugins.observer.baselines import MOMENTUM_METHODS, Scores, momentum_inputs, momentum_residuals
from taskqp_plugins.observer.features import feature_matrix, measurement_offset

SITES = {"l_gripper": "hand", "LForeArm": "forearm", "LBicep": "upper_arm"}
FIXED = " fixed δ"  # suffix: a family with a spread model, thresholded at δ alone
ORDER = (
    *("raw", "bias", "linear", "tree", "xgboost", "linear+xgboost"),
    *("xgboost+history" + FIXED, "xgboost+history", *MOMENTUM_METHODS),
)
LABELS = {
    "raw": "raw ε threshold",
    "bias": "constant bias",
    "linear": "linear regression",
    "tree": "single regression tree",
    "xgboost": "boosted trees (paper)",
    "linear+xgboost": "linear + boosted trees, own history (beyond)",
    "xgboost+history" + FIXED: "boosted trees, every joint's history, δ alone (beyond)",
    "xgboost+history": "boosted trees, every joint's history, spread threshold (beyond)",
    "momentum_oracle": "momentum observer, true τ (oracle)",
    "momentum_noisy": "momentum observer, noisy τ ×0.8",
}
STEP_RISE = 0.1  # s: a push whose force ramps up faster than this is step-like, else a slow ramp
TAU_EXT_MIN = 0.05  # N·m: below, the sign of τ_ext is not a direction
CLEAR_AFTER = 0.3  # s: a chance window starts at least this long after a push ended


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("models", metavar="MODELS", help="model directory from `taskqp observer train`")
    parser.add_argument("--out", required=True, metavar="REPORT", help="report directory")
    parser.add_argument("--free", metavar="DIR", nargs="+", help="unseen free-motion datasets")
    parser.add_argument("--fast", metavar="DIR", nargs="+", help="free motion faster than training")
    parser.add_argument("--touch", metavar="DIR", nargs="+", help="touch-scenario datasets")
    parser.add_argument(
        "--train",
        metavar="DIR",
        help="training data, to calibrate the momentum thresholds (default: the card's)",
    )
    parser.add_argument("--delta", type=float, nargs="+", help="deg (default: the card's δ, then 1.0)")
    parser.add_argument("--window", type=float, default=0.1, help="s after onset a detection counts")
    parser.add_argument("--robot", default="pepper", help="robot module of the momentum observer")
    parser.add_argument("--no-momentum", action="store_true", help="skip the momentum-observer baselines")
    parser.add_argument(
        "--momentum-rows", type=int, default=60_000, help="training rows that calibrate θ (whole episodes)"
    )


# -- metrics on flags ----------------------------------------------------------------------------
def fp_stats(flags: np.ndarray, episode: np.ndarray, dt: float) -> dict[str, Any]:
    """False positives of free-motion flags (rows × joints): per-joint and any-joint sample rates, and
    false alarms per minute (rising edges of the any-joint flag within an episode)."""
    anyf: np.ndarray = np.asarray(flags.any(axis=1))
    start = np.r_[True, episode[1:] != episode[:-1]]
    edges = anyf & (start | ~np.r_[False, anyf[:-1]])
    minutes = len(anyf) * dt / 60.0
    return {
        "per_joint": flags.mean(axis=0).tolist(),
        "any": float(anyf.mean()),
        "per_min_any": float(edges.sum() / minutes) if minutes else 0.0,
    }


@dataclass(frozen=True)
class Push:
    id: int
    onset: int  # row of the first force
    end: int  # row after the last
    force: float  # N, the push's nominal level
    site: str
    profile: str  # "step" or "ramp"
    still: bool


def find_pushes(table: Any, manifest: dict[str, Any], dt: float) -> list[Push]:
    """The pushes a touch dataset's manifest lists, located in its rows (push ids restart per worker)."""
    if "pushes" not in manifest:
        raise ConfigError("not a touch dataset: its manifest lists no 'pushes'", loc=("pushes",))
    pid = np.asarray(table["push_id"])
    worker = dataset.worker_of(np.asarray(table["episode"]))
    out = []
    for entry in manifest["pushes"]:
        rows = np.flatnonzero((pid == entry["push_id"]) & (worker == entry["worker"]))
        if not len(rows):  # sent at the very end of a run, never answered by a recorded reading
            continue
        out.append(
            Push(
                int(entry["push_id"]),
                int(rows[0]),
                int(rows[-1]) + 1,
                float(round(entry["level"], 6)),
                SITES.get(entry["link"], entry["link"]),
                "step" if entry["ramp"] <= STEP_RISE else "ramp",
                bool(entry["still"]),
            )
        )
    return out


def detect(anyflag: np.ndarray, pushes: list[Push], window: int) -> list[int | None]:
    """Per push the latency (rows) to the first any-joint flag within ``window`` rows, or None."""
    out: list[int | None] = []
    for p in pushes:
        hit = np.flatnonzero(anyflag[p.onset : min(p.onset + window, p.end, len(anyflag))])
        out.append(int(hit[0]) if len(hit) else None)
    return out


def chance_windows(table: Any, pushes: list[Push], window: int, dt: float) -> np.ndarray:
    """Start rows of non-overlapping push-free windows of ``window`` rows: no push and no contact in
    them, inside one episode, and at least CLEAR_AFTER after any push."""
    n = table.num_rows
    episode = np.asarray(table["episode"])
    busy = np.asarray(table["contact"], dtype=bool) | (np.asarray(table["push_id"]) >= 0)
    clear = round(CLEAR_AFTER / dt)
    for p in pushes:
        busy[p.onset : min(n, p.end + clear)] = True
    starts = []
    k = 0
    while k + window <= n:
        seg = slice(k, k + window)
        if not busy[seg].any() and episode[k] == episode[k + window - 1]:
            starts.append(k)
            k += window
        else:
            k += 1
    return np.asarray(starts, dtype=int)


def direction_counts(
    scores: Scores, flags: np.ndarray, tau_ext: np.ndarray, pushes: list[Push]
) -> tuple[int, int]:
    """(right, total) over flagged samples during pushes where τ_ext is not negligible: sign(r) right."""
    right = total = 0
    for p in pushes:
        seg = slice(p.onset, p.end)
        f = flags[seg] & (np.abs(tau_ext[seg]) >= TAU_EXT_MIN)
        ok = np.sign(scores.residual[seg]) == scores.direction_sign * np.sign(tau_ext[seg])
        right += int((f & ok).sum())
        total += int(f.sum())
    return right, total


# -- the command ---------------------------------------------------------------------------------
@dataclass
class Data:
    """One evaluation dataset with every method's residuals (and, for touch sets, its pushes)."""

    kind: str  # "free", "fast" or "touch"
    path: str
    table: Any
    manifest: dict[str, Any]
    scores: dict[str, Scores]
    pushes: list[Push]
    chance_starts: np.ndarray  # rows starting push-free windows (touch sets)


def _stack(table: Any, kind: str, joints: list[str]) -> np.ndarray:
    return np.column_stack([np.asarray(table[f"{kind}.{j}"], dtype=float) for j in joints])


def _momentum_observer(robot: str, manifest: dict[str, Any], joints: list[str]) -> Any:
    from taskqp.robot.model import load_robot
    from taskqp.sim.config import SimConfig
    from taskqp_plugins.observer.momentum import MomentumObserver

    sim = SimConfig.model_validate({k: v for k, v in manifest["sim"].items() if k != "file"})
    act = [sim.actuators.for_joint(j) for j in joints]
    return MomentumObserver(
        load_robot(robot),
        joints,
        float(manifest["dt"]),
        armature=[a.armature for a in act],
        coulomb=[a.coulomb for a in act],
        viscous=[a.viscous for a in act],
    )


def _first_episodes(table: Any, rows: int) -> Any:
    """The leading whole episodes of ``table`` with at most ``rows`` rows (at least one episode)."""
    episode = np.asarray(table["episode"])
    ends = np.flatnonzero(np.r_[episode[1:] != episode[:-1], True]) + 1
    fit = ends[ends <= rows]
    return table.slice(0, int(fit[-1]) if len(fit) else int(ends[0]))


def run(args: argparse.Namespace) -> int:
    sets = [("free", d) for d in args.free or []] + [("fast", d) for d in args.fast or []]
    sets += [("touch", d) for d in args.touch or []]
    if not sets:
        raise ConfigError(
            "give at least one of --free, --fast, --touch (datasets from `taskqp observer collect`)"
        )
    out = Path(args.out)
    fams = models.families(args.models)
    loaded = {kind: models.load(d) for kind, d in fams.items()}
    card = next(iter(loaded.values()))[0]
    joints, arm, dt = list(card.joints), list(card.arm_joints), card.dt
    deltas = list(args.delta or dict.fromkeys([card.delta_deg, 1.0]))
    union = list(
        dict.fromkeys(n for _, fitted in loaded.values() for j in joints for n in fitted[j].features)
    )
    chosen = {k: [f[j] for j in joints] for k, (_, f) in loaded.items()}
    kappa = {k: models.spread_k(m) for k, m in chosen.items()}
    compiled = {k: models.compile_models(m, union, spread=bool(kappa[k].any())) for k, m in chosen.items()}
    window = max(1, round(args.window / dt))

    momentum = None
    theta: dict[str, np.ndarray] = {}
    if not args.no_momentum:
        train_dir = Path(args.train or (card.dataset.model_extra or {}).get("path") or ".")
        table, manifest = dataset.read_dataset(train_dir)
        momentum = _momentum_observer(args.robot, manifest, joints)
        calib = _first_episodes(table, args.momentum_rows)
        calib_r = momentum_residuals(momentum, momentum_inputs(calib, joints))
        theta = {k: np.abs(v).max(axis=0) for k, v in calib_r.items()}
        _log(
            f"momentum thresholds from {calib.num_rows} rows of {train_dir}: "
            + "; ".join(f"{k} " + ", ".join(f"{t:.2f}" for t in v) + " N·m" for k, v in theta.items())
        )

    data: list[Data] = []
    for kind, directory in sets:
        table, manifest = dataset.read_dataset(directory)
        if list(manifest["arm_joints"]) != arm or any(f"eps.{j}" not in table.column_names for j in joints):
            raise ConfigError(
                f"{directory}: its arm joints {manifest['arm_joints']} are not the models' {arm}"
            )
        X = feature_matrix(table, union, arm, dt, measurement_offset=measurement_offset(card.latency_cycles))
        eps = _stack(table, "eps", joints)
        scores = {"raw": Scores("raw", eps, "rad", -1.0)}
        for family, jm in compiled.items():
            pred, n = jm.predict(X), len(joints)
            r = eps - pred[:, :n]
            if kappa[family].any():  # the family's own threshold, and δ alone beside it
                scores[family + FIXED] = Scores(family + FIXED, r, "rad", -1.0)
                scores[family] = Scores(family, r, "rad", -1.0, floor=kappa[family] * pred[:, n:])
            else:
                scores[family] = Scores(family, r, "rad", -1.0)
        if momentum is not None:
            for family, r in momentum_residuals(momentum, momentum_inputs(table, joints)).items():
                scores[family] = Scores(family, r, "N·m", 1.0, theta[family])
        pushes = find_pushes(table, manifest, dt) if kind == "touch" else []
        starts = chance_windows(table, pushes, window, dt) if kind == "touch" else np.zeros(0, int)
        data.append(Data(kind, str(directory), table, manifest, scores, pushes, starts))
        _log(
            f"{kind}: {table.num_rows} rows from {directory}" + (f", {len(pushes)} pushes" if pushes else "")
        )

    delta_ref = math.radians(card.delta_deg)
    reports = {d: _report(data, joints, math.radians(d), delta_ref, window, dt) for d in deltas}
    out.mkdir(parents=True, exist_ok=True)
    for i, (d, rep) in enumerate(reports.items()):
        (out / ("report.json" if i == 0 else f"report-{d:g}deg.json")).write_text(
            json.dumps(rep, indent=1) + "\n"
        )
    _roc(out / "roc.png", data, delta_ref, window, dt)
    (out / "report.md").write_text(_markdown(reports, data, joints, card))
    _log(f"wrote {out / 'report.md'}, report.json, roc.png")
    return 0


def _log(msg: str) -> None:
    print(f"taskqp observer evaluate: {msg}", flush=True)


def _fp_block(
    sets: list[Data], m: str, joints: list[str], delta: float, delta_ref: float, dt: float
) -> dict[str, Any]:
    flags = np.concatenate([d.scores[m].flags(delta, delta_ref) for d in sets])
    # Episode ids of different datasets must not join: offset them by dataset.
    episode = np.concatenate([np.asarray(d.table["episode"]) + (i << 40) for i, d in enumerate(sets)])
    st = fp_stats(flags, episode, dt)
    return {
        "fp_rate": dict(zip(joints, st["per_joint"], strict=True)) | {"any": st["any"]},
        "fp_per_min_any": st["per_min_any"],
    }


def _report(
    data: list[Data], joints: list[str], delta: float, delta_ref: float, window: int, dt: float
) -> dict[str, Any]:
    methods: dict[str, Any] = {}
    for m in [m for m in ORDER if m in data[0].scores]:
        entry: dict[str, Any] = {}
        for kind in ("free", "fast"):
            sets = [d for d in data if d.kind == kind]
            if sets:
                block = _fp_block(sets, m, joints, delta, delta_ref, dt)
                entry |= block if kind == "free" else {"fast": block}
        touch = [d for d in data if d.kind == "touch"]
        if touch:
            entry |= _touch_metrics(touch, m, delta, delta_ref, window, dt, joints)
        methods[m] = entry
    return {
        "methods": methods,
        "delta_deg": math.degrees(delta),
        "samples": sum(d.table.num_rows for d in data),
        "window_s": window * dt,
        "datasets": {d.path: d.kind for d in data},
    }


def _touch_metrics(
    sets: list[Data], m: str, delta: float, delta_ref: float, window: int, dt: float, joints: list[str]
) -> dict[str, Any]:
    groups: dict[str, list[int | None]] = {}
    fired: list[bool] = []
    right = total = 0
    for d in sets:
        s = d.scores[m]
        flags = s.flags(delta, delta_ref)
        anyf: np.ndarray = np.asarray(flags.any(axis=1))
        fired += [bool(anyf[k : k + window].any()) for k in d.chance_starts]
        for p, lat in zip(d.pushes, detect(anyf, d.pushes, window), strict=True):
            suffix = "" if p.profile == "step" else "_ramp"
            groups.setdefault(f"{p.force:g}N_{p.site}{suffix}", []).append(lat)
            groups.setdefault(f"{p.force:g}N_any{suffix}", []).append(lat)
        r, t = direction_counts(s, flags, _stack(d.table, "tau_ext", joints), d.pushes)
        right, total = right + r, total + t
    chance = float(np.mean(fired)) if fired else float("nan")
    detection = {}
    for key in sorted(groups, key=lambda k: (k.endswith("_ramp"), float(k.split("N_")[0]), k)):
        hits = [x for x in groups[key] if x is not None]
        detection[key] = {
            "rate": len(hits) / len(groups[key]),
            "chance": chance,
            "median_latency_ms": float(np.median(hits) * dt * 1000) if hits else None,
            "n": len(groups[key]),
        }
    return {
        "detection": detection,
        "direction_accuracy": right / total if total else None,
        "chance_windows": len(fired),
    }


def _roc(path: Path, data: list[Data], delta_ref: float, window: int, dt: float) -> None:
    """Detection of 10 N hand step pushes against free-motion false positives and against chance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    free = [d for d in data if d.kind == "free"]
    touch = [d for d in data if d.kind == "touch"]
    sweep = np.radians(np.geomspace(0.2, 8.0, 30))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for m in [m for m in ORDER if m in data[0].scores]:
        fp: list[float] = []
        det: list[float] = []
        chance: list[float] = []
        for delta in sweep:
            if free:
                fp.append(
                    np.mean(np.concatenate([d.scores[m].flags(delta, delta_ref).any(axis=1) for d in free]))
                )
            hits, fired = [], []
            for d in touch:
                anyf: np.ndarray = np.asarray(d.scores[m].flags(delta, delta_ref).any(axis=1))
                sel = [p for p in d.pushes if p.site == "hand" and p.force == 10 and p.profile == "step"]
                hits += [x is not None for x in detect(anyf, sel, window)]
                fired += [bool(anyf[k : k + window].any()) for k in d.chance_starts]
            det.append(float(np.mean(hits)) if hits else math.nan)
            chance.append(float(np.mean(fired)) if fired else math.nan)
        if free and touch:
            line = axes[0].plot(
                100 * np.maximum(np.asarray(fp), 1e-5), 100 * np.asarray(det), ".-", label=LABELS[m]
            )[0]
        elif free:
            line = axes[0].plot(
                np.degrees(sweep), 100 * np.maximum(np.asarray(fp), 1e-5), ".-", label=LABELS[m]
            )[0]
        else:
            line = None
        if touch:
            color = line.get_color() if line is not None else None
            axes[1].plot(
                100 * np.maximum(np.asarray(chance), 1e-3),
                100 * np.asarray(det),
                ".-",
                color=color,
                label=LABELS[m],
            )
    ms = f"{window * dt * 1000:.0f} ms"
    if free and touch:
        axes[0].set_xlabel("false positives, any joint, unseen free motion (% of samples)")
        axes[0].set_ylabel(f"10 N hand step pushes detected within {ms} (%)")
    elif free:
        axes[0].set_xlabel("δ (deg)")
        axes[0].set_ylabel("false positives, any joint (% of samples)")
        axes[0].set_yscale("log")
    axes[1].set_xlabel(f"chance: push-free {ms} windows that fire (%)")
    axes[1].set_ylabel(f"10 N hand step pushes detected within {ms} (%)")
    for ax in axes:
        ax.set_xscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("over δ = 0.2–8° (momentum observers: θ scaled by δ / δ_card)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _pct(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{100 * x:.3g}"


def _markdown(reports: dict[float, dict[str, Any]], data: list[Data], joints: list[str], card: Any) -> str:
    lines = ["# Contact observer evaluation", ""]
    lines.append(
        "Datasets: "
        + ", ".join(f"{d.path} ({d.kind}, {d.table.num_rows} rows)" for d in data)
        + f"; models trained on {card.dataset.rows} rows (dataset sha256 {card.dataset.sha256[:12]}…)."
    )
    lines += [
        "",
        "Rates in % (of samples for false positives, of pushes for detection). Momentum observers: θ_j = "
        f"largest |r_j| on training free motion, scaled by δ / {card.delta_deg:g}°. Chance = the same "
        "detection test on equally long push-free windows of the touch runs.",
    ]
    for delta, rep in reports.items():
        methods = rep["methods"]
        lines += ["", f"## δ = {delta:g}°", ""]
        for block, title in (("", "Unseen free motion"), ("fast", "Free motion faster than training")):
            rows = [(m, e.get("fast") if block else e) for m, e in methods.items()]
            rows = [(m, e) for m, e in rows if e and "fp_rate" in e]
            if not rows:
                continue
            lines += [f"### {title}: false positives (% of samples)", ""]
            lines.append("| method | " + " | ".join(joints) + " | any joint | false alarms / min |")
            lines.append("|---" * (len(joints) + 3) + "|")
            for m, e in rows:
                fp = e["fp_rate"]
                lines.append(
                    f"| {LABELS[m]} | "
                    + " | ".join(_pct(fp[j]) for j in joints)
                    + f" | {_pct(fp['any'])} | {e['fp_per_min_any']:.3g} |"
                )
            lines.append("")
        touch = [(m, e) for m, e in methods.items() if "detection" in e]
        if not touch:
            continue
        keys = list(touch[0][1]["detection"])
        for suffix, title in (("", "step pushes (20 ms ramp)"), ("_ramp", "slow ramps (1 s)")):
            levels = [k for k in keys if k.endswith(f"N_any{suffix}")]
            lines += [
                f"### Touch, {title} at any site: % detected within {rep['window_s'] * 1000:.0f} ms "
                "/ median latency (ms)",
                "",
                "| method | " + " | ".join(k.split("_")[0] for k in levels) + " | chance | direction |",
                "|---" * (len(levels) + 3) + "|",
            ]
            for m, e in touch:
                det = e["detection"]
                cells = [
                    _pct(det[k]["rate"])
                    + (
                        f" / {det[k]['median_latency_ms']:.0f}"
                        if det[k]["median_latency_ms"] is not None
                        else ""
                    )
                    for k in levels
                ]
                chance = next(iter(det.values()))["chance"]
                lines.append(
                    f"| {LABELS[m]} | "
                    + " | ".join(cells)
                    + f" | {_pct(chance)} | {_pct(e['direction_accuracy'])} |"
                )
            lines.append("")
        site_keys = [k for k in keys if "_any" not in k and not k.endswith("_ramp")]
        lines += [
            "### Touch, step pushes per site: % detected (pushes)",
            "",
            "| method | " + " | ".join(site_keys) + " |",
            "|---" * (len(site_keys) + 1) + "|",
        ]
        for m, e in touch:
            det = e["detection"]
            lines.append(
                f"| {LABELS[m]} | "
                + " | ".join(f"{_pct(det[k]['rate'])} ({det[k]['n']})" for k in site_keys)
                + " |"
            )
        lines.append("")
    lines += ["![ROC over δ](roc.png)", ""]
    return "\n".join(lines)
