"""``taskqp observer train DIR --out MODELS``: the paper's Sec. III-B analysis, per monitored joint.

1. variable importance (gain) of a boosted model on every candidate (Fig. 1);
2. 4-fold cross-validated RMSE and MAX as the most important features are added one by one; the count
   is the smallest whose mean MAX is within 5 % of the best (the paper's reading of Fig. 2);
3. the ensemble size N × learning rate η grid (Fig. 3): the smallest N within 0.02° of the best RMSE;
4. the maximum depth sweep with training/validation RMSE, MAX and false-positive rate at δ (Fig. 4): the
   depth with the fewest validation false positives (ties: smaller MAX, then shallower).

Folds are contiguous groups of episodes, not shuffled rows: neighbouring 12 ms samples are nearly
equal, and shuffling would validate on the training set's own neighbours. The search may run on every
s-th row (``--search-rows``, said in the output and the card); the final models use every row.
``--paper-defaults`` skips the search: the 6 most important features, N = 50, η = 0.3, depth 8.

Besides the paper's model every baseline family is fitted on the same features (``linear``, ``tree``,
``bias``), and the beyond-the-paper families on those plus history features: ``xgboost+history`` (the
history of every monitored joint, and its spread model: the held-out |r| of its own cross-validation,
on the search rows) and ``linear+xgboost`` (the joint's own).

Joints train in parallel (``--jobs``), each XGBoost fit on one thread: OpenMP threads that wait for
each other at every tree level spin on a shared 2-core machine, where two single-threaded fits side by
side cost a fraction of the CPU of one fit on two threads.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xgboost as xgb
from tqdm import tqdm

from taskqp.errors import ConfigError
from taskqp_plugins.observer import dataset, distributed, models
from taskqp_plugins.observer.features import (
    HISTORY_KINDS,
    INSTANT_KINDS,
    candidate_names,
    feature_matrix,
    measurement_offset,
)

PAPER_FEATURES, PAPER_N, PAPER_ETA, PAPER_DEPTH = 6, 50, 0.3, 8  # Sec. III-B's choices
FOLDS = 4
ETAS = (0.05, 0.1, 0.3, 0.5)
MAX_N = 200
N_GRID = (10, 25, 50, 100, 150, 200)
DEPTHS = (2, 3, 4, 5, 6, 7, 8, 9, 10, 12)
TREE_DEPTHS = (6, 8, 10, 12, 14)
RMSE_TOL_DEG = 0.02  # the paper's "difference < 0.02°" between grid points
MAX_TOL = 0.05  # relative: a feature count whose MAX is within 5 % of the best is as good
# History kinds the beyond-paper models add (eps_lag would learn the contact itself).
HISTORY = tuple(k for k in HISTORY_KINDS if k != "eps_lag")
FAMILIES = ("xgboost", "xgboost+history", "linear+xgboost", "linear", "tree", "bias")
PAPER_FAMILIES = ("xgboost", "linear", "tree", "bias")  # --paper-defaults: the paper's analysis
# xgboost+history: the joint's own history and these kinds of the other monitored joints (whose motion
# moves this joint's gear in its gap); its own N, η, depth. Chosen on validation free motion (seeds
# that training and evaluation never use, docs/observer.md), fixed so that --paper-defaults and the
# search train the same model.
OTHER_HISTORY = ("tau_d_lag4", "tau_d_lag8", "tau_sign_mean", "move_since_reversal", "tau_d_ema")
HISTORY_N, HISTORY_ETA, HISTORY_DEPTH = 100, 0.15, 8
# κ of its spread threshold max(δ, κ · spread), chosen on the same validation free motion: the smallest
# of 2.5, 3, 3.5, 4 that put the any-joint false positives at 1° 3.5× below the paper's model (3× with a
# margin for the set-to-set spread; 2.75×, 3.20×, 3.56×, 3.82×).
SPREAD_K = 3.5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("data", metavar="DIR", help="dataset written by `taskqp observer collect`")
    parser.add_argument("--out", required=True, metavar="MODELS", help="model directory to write")
    parser.add_argument(
        "--paper-defaults", action="store_true", help="6 features, N=50, η=0.3, depth 8; no search"
    )
    parser.add_argument("--joints", nargs="+", help="monitored joints (default: the dataset's)")
    parser.add_argument("--delta", type=float, default=2.5, help="deg, threshold of the FP rate")
    parser.add_argument("--max-features", type=int, default=12, help="largest feature count tried")
    parser.add_argument(
        "--search-rows", type=int, default=60_000, help="rows the search uses (every s-th row)"
    )
    parser.add_argument(
        "--families",
        nargs="+",
        choices=FAMILIES,
        help="model families to fit (default: all; with --paper-defaults the paper's and its baselines)",
    )
    parser.add_argument("--jobs", type=int, default=2, help="joints trained in parallel")
    parser.add_argument("--nthread", type=int, default=1, help="XGBoost threads per fit")
    parser.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="train the final models on this Dask scheduler (tcp://host:port; the taskqp[dask] extra)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


# -- cross-validation ------------------------------------------------------------------------------
def folds(episode: np.ndarray, k: int = FOLDS) -> np.ndarray:
    """Fold id per row: whole episodes, contiguous, balanced by rows; contiguous row blocks when whole
    episodes cannot fill every fold (fewer than k, or one longer than a fold)."""
    n = len(episode)
    blocks = np.minimum(np.arange(n) * k // max(n, 1), k - 1)
    starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]])
    if len(starts) < k:
        return blocks
    sizes = np.diff(np.r_[starts, n])
    fold_of_episode = (np.minimum(np.cumsum(sizes) - sizes / 2, n - 1) * k // n).astype(int)
    if len(np.unique(fold_of_episode)) < k:  # an empty fold would validate on nothing
        return blocks
    return np.repeat(fold_of_episode, sizes)


def error_stats(residual: np.ndarray, delta: float) -> dict[str, float]:
    """RMSE, MAX (deg) and the false-positive rate |residual| ≥ δ (δ in rad) of free-motion residuals."""
    a = np.abs(residual)
    return {
        "rmse_deg": float(np.degrees(np.sqrt(np.mean(residual**2)))),
        "max_deg": float(np.degrees(a.max())) if len(a) else 0.0,
        "fp_rate": float(np.mean(a >= delta)) if len(a) else 0.0,
    }


@dataclass
class Split:
    X: np.ndarray
    y: np.ndarray
    fold: np.ndarray

    def pairs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(self.fold != f, self.fold == f) for f in range(FOLDS)]


def cv_fit(
    split: Split,
    cols: Sequence[int],
    kind: str,
    names: Sequence[str],
    delta: float,
    *,
    with_train: bool = False,
    held_out: np.ndarray | None = None,
    **hyper: Any,
) -> dict[str, float]:
    """Mean over folds of validation RMSE, MAX and FP rate for one configuration (and the training
    folds' own, ``train_*``, with ``with_train``); ``held_out`` receives every row's residual from the
    fold that did not train on it."""
    rows: list[dict[str, float]] = []
    X = split.X[:, cols]
    if kind in models.TREE_KINDS and "cuts" not in hyper:
        hyper["cuts"] = sketch(split, cols, hyper.get("nthread", 1))
    for tr, va in split.pairs():
        m = models.fit(kind, X[tr], split.y[tr], [names[c] for c in cols], **hyper)
        residual = split.y[va] - m.predict_batch(X[va])
        if held_out is not None:
            held_out[va] = residual
        row = error_stats(residual, delta)
        if with_train:
            train = error_stats(split.y[tr] - m.predict_batch(X[tr]), delta)
            row |= {f"train_{k}": v for k, v in train.items()}
        rows.append(row)
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


def sketch(split: Split, cols: Sequence[int], nthread: int) -> xgb.QuantileDMatrix:
    """The histogram bins of these features on the search rows, shared by every fit on them."""
    return xgb.QuantileDMatrix(split.X[:, cols], nthread=nthread)


def importance(X: np.ndarray, y: np.ndarray, names: Sequence[str], nthread: int) -> dict[str, float]:
    """Relative gain importance (sums to 1) of a paper-sized boosted model on every candidate."""
    params = models.xgb_params(PAPER_DEPTH, PAPER_ETA, nthread)
    booster = xgb.train(
        params, xgb.QuantileDMatrix(X, y, feature_names=list(names), nthread=nthread), PAPER_N
    )
    gain = {k: float(np.sum(v)) for k, v in booster.get_score(importance_type="total_gain").items()}
    total = sum(gain.values()) or 1.0
    return {n: gain.get(n, 0.0) / total for n in names}


def grid_curves(split: Split, cols: Sequence[int], nthread: int) -> dict[float, np.ndarray]:
    """η → mean validation RMSE (deg) after each of MAX_N rounds (one training per fold and η)."""
    out: dict[float, np.ndarray] = {}
    for eta in ETAS:
        curves = []
        for tr, va in split.pairs():
            dtr = xgb.QuantileDMatrix(split.X[tr][:, cols], split.y[tr], nthread=nthread)
            dva = xgb.QuantileDMatrix(split.X[va][:, cols], split.y[va], ref=dtr, nthread=nthread)
            result: dict[str, Any] = {}
            params = models.xgb_params(PAPER_DEPTH, eta, nthread) | {"eval_metric": "rmse"}
            xgb.train(params, dtr, MAX_N, evals=[(dva, "val")], evals_result=result, verbose_eval=False)
            curves.append(np.asarray(result["val"]["rmse"]))
        out[eta] = np.degrees(np.mean(curves, axis=0))
    return out


def choose_count(maxes: Sequence[float]) -> int:
    best = min(maxes)
    return next(i + 1 for i, m in enumerate(maxes) if m <= best * (1 + MAX_TOL))


def choose_grid(curves: dict[float, np.ndarray]) -> tuple[int, float]:
    best = min(float(c[n - 1]) for c in curves.values() for n in N_GRID)
    for n in N_GRID:
        eta, rmse = min(((e, float(c[n - 1])) for e, c in curves.items()), key=lambda p: p[1])
        if rmse <= best + RMSE_TOL_DEG:
            return n, eta
    raise AssertionError("unreachable: the best grid point is within tolerance of itself")


def choose_depth(sweep: dict[int, dict[str, float]]) -> int:
    return min(sweep, key=lambda d: (sweep[d]["fp_rate"], sweep[d]["max_deg"], d))


# -- figures ---------------------------------------------------------------------------------------
def _figures(out: Path, joint: str, analysis: dict[str, Any], delta_deg: float) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths: list[Path] = []
    out.mkdir(parents=True, exist_ok=True)

    imp = analysis["importance"]
    names = sorted(imp, key=lambda n: imp[n], reverse=True)
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.bar(range(len(names)), [100 * imp[n] for n in names])
    ax.set_xticks(range(len(names)), names, rotation=70, ha="right", fontsize=7)
    ax.set_ylabel("relative gain importance (%)")
    ax.set_title(f"{joint}: variable importance (Fig. 1)")
    paths.append(_save(fig, out / f"{joint}-importance.png"))

    if "feature_count" in analysis:
        fc = analysis["feature_count"]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(fc["count"], fc["rmse_deg"], "o-", label="mean CV RMSE")
        ax.plot(fc["count"], fc["max_deg"], "s-", label="mean CV MAX")
        ax.axvline(fc["chosen"], color="r", ls="--", label=f"chosen: {fc['chosen']}")
        ax.set_xlabel("most important features used")
        ax.set_ylabel("validation error (deg)")
        ax.set_yscale("log")
        ax.legend()
        ax.set_title(f"{joint}: feature count (Fig. 2)")
        paths.append(_save(fig, out / f"{joint}-features.png"))

    if "grid" in analysis:
        g = analysis["grid"]
        fig, ax = plt.subplots(figsize=(6, 4))
        for eta, curve in g["rmse_deg"].items():
            ax.plot(range(1, len(curve) + 1), curve, label=f"η = {eta}")
        ax.axvline(g["chosen"]["n_estimators"], color="r", ls="--", label="chosen")
        ax.set_xlabel("ensemble size N")
        ax.set_ylabel("mean CV RMSE (deg)")
        ax.set_ylim(top=min(ax.get_ylim()[1], 2 * min(min(c) for c in g["rmse_deg"].values())))
        ax.legend()
        ax.set_title(f"{joint}: N × η (Fig. 3)")
        paths.append(_save(fig, out / f"{joint}-grid.png"))

    if "depth" in analysis:
        d = analysis["depth"]
        depths = [int(k) for k in d["sweep"]]
        rows = list(d["sweep"].values())
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
        top.plot(depths, [100 * r["fp_rate"] for r in rows], "o-")
        top.axhline(0.1, color="r", ls="--", label="0.1 %")
        top.set_ylabel(f"validation FP at {delta_deg}° (%)")
        top.legend()
        for key, style in (("rmse_deg", "o-"), ("max_deg", "s-")):
            bottom.plot(depths, [r[key] for r in rows], style, label=f"validation {key[:-4].upper()}")
            bottom.plot(
                depths,
                [r[f"train_{key}"] for r in rows],
                style + "-",
                alpha=0.6,
                label=f"train {key[:-4].upper()}",
            )
        bottom.axvline(d["chosen"], color="r", ls="--")
        bottom.set_yscale("log")
        bottom.set_xlabel("maximum tree depth")
        bottom.set_ylabel("error (deg)")
        bottom.legend(fontsize=7)
        top.set_title(f"{joint}: depth (Fig. 4)")
        paths.append(_save(fig, out / f"{joint}-depth.png"))
    return paths


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# -- the command -----------------------------------------------------------------------------------
def dataset_hash(directory: Path, manifest: dict[str, Any]) -> str:
    """sha256 of the manifest and every shard's bytes: names the exact data a model was trained on."""
    h = hashlib.sha256((directory / dataset.MANIFEST).read_bytes())
    for shard in manifest["shards"]:
        h.update((directory / shard["file"]).read_bytes())
    return h.hexdigest()


def _log(msg: str) -> None:
    tqdm.write(f"taskqp observer train: {msg}")  # above the progress bar, if one is shown


FinalFit = Callable[[str, list[int], dict[str, Any]], models.JointModel]


def train_joint(
    joint: str,
    monitored: Sequence[str],
    split: Split,
    stride: int,
    names: list[str],
    args: argparse.Namespace,
    final: FinalFit,
) -> tuple[dict[str, models.JointModel], dict[str, Any]]:
    """Every requested family for one joint, and the analysis behind the paper's model: the search
    and the cross-validation on ``split`` (every ``stride``-th row), the final models by
    ``final(kind, columns, hyper)`` on every row."""
    delta = math.radians(args.delta)
    paper_cols = [i for i, n in enumerate(names) if n.rpartition(".")[2] in INSTANT_KINDS]
    nthread = args.nthread
    analysis: dict[str, Any] = {"search_rows": len(split.y), "search_stride": stride}

    imp = importance(split.X[:, paper_cols], split.y, [names[c] for c in paper_cols], nthread)
    analysis["importance"] = imp
    ranked = sorted(paper_cols, key=lambda c: imp[names[c]], reverse=True)
    if args.paper_defaults:
        count, n_est, eta, depth = PAPER_FEATURES, PAPER_N, PAPER_ETA, PAPER_DEPTH
    else:
        counts = list(range(1, min(args.max_features, len(ranked)) + 1))
        per_count = [
            cv_fit(split, ranked[:k], "xgboost", names, delta, nthread=nthread, **_paper_hyper())
            for k in counts
        ]
        count = choose_count([r["max_deg"] for r in per_count])
        analysis["feature_count"] = {
            "count": counts,
            "rmse_deg": [r["rmse_deg"] for r in per_count],
            "max_deg": [r["max_deg"] for r in per_count],
            "fp_rate": [r["fp_rate"] for r in per_count],
            "chosen": count,
        }
        curves = grid_curves(split, ranked[:count], nthread)
        n_est, eta = choose_grid(curves)
        analysis["grid"] = {
            "rmse_deg": {str(e): [float(v) for v in c] for e, c in curves.items()},
            "chosen": {"n_estimators": n_est, "eta": eta},
        }
        sweep = {
            d: cv_fit(
                split,
                ranked[:count],
                "xgboost",
                names,
                delta,
                n_estimators=n_est,
                eta=eta,
                depth=d,
                nthread=nthread,
                with_train=True,
            )
            for d in DEPTHS
        }
        depth = choose_depth(sweep)
        analysis["depth"] = {"sweep": {str(d): r for d, r in sweep.items()}, "chosen": depth}
    cols = ranked[: int(count)]
    own = [names.index(f"{joint}.{k}") for k in HISTORY]
    others = [names.index(f"{j}.{k}") for j in monitored if j != joint for k in OTHER_HISTORY]
    family_cols = {
        "xgboost": cols,
        "linear": cols,
        "tree": cols,
        "bias": cols,
        "linear+xgboost": cols + own,
        "xgboost+history": cols + own + others,
    }
    hyper = {"n_estimators": n_est, "eta": eta, "depth": depth, "nthread": nthread}
    fitted: dict[str, models.JointModel] = {}
    for kind in args.families:
        fc = family_cols[kind]
        kind_hyper: dict[str, Any] = dict(hyper)
        if kind == "xgboost+history":
            kind_hyper |= {"n_estimators": HISTORY_N, "eta": HISTORY_ETA, "depth": HISTORY_DEPTH}
        if kind == "tree":
            if args.paper_defaults:
                kind_hyper["depth"] = 10
            else:
                tree_sweep = {
                    d: cv_fit(split, fc, "tree", names, delta, depth=d, nthread=nthread) for d in TREE_DEPTHS
                }
                kind_hyper["depth"] = min(tree_sweep, key=lambda d: tree_sweep[d]["rmse_deg"])
                analysis["tree_depth"] = {
                    "sweep": {str(d): r for d, r in tree_sweep.items()},
                    "chosen": kind_hyper["depth"],
                }
        if kind in models.TREE_KINDS:  # the final fit bins as the cross-validation did
            kind_hyper["cuts"] = sketch(split, fc, nthread)
        held_out = np.zeros(len(split.y)) if kind == "xgboost+history" else None
        if kind == "xgboost" and "depth" in analysis:
            cv = analysis["depth"]["sweep"][str(depth)]
        else:
            cv = cv_fit(split, fc, kind, names, delta, held_out=held_out, **kind_hyper)
        model = final(kind, fc, kind_hyper)
        model.cv = {k: v for k, v in cv.items() if not k.startswith("train_")}
        if held_out is not None:  # on the search rows: the only ones with held-out residuals
            model.spread = models.fit_spread(
                split.X[:, fc], np.abs(held_out), nthread=nthread, cuts=kind_hyper.get("cuts")
            )
            model.spread_k, model.spread_hyper = SPREAD_K, dict(models.SPREAD_HYPER)
        fitted[kind] = model
    return fitted, analysis


def _paper_hyper() -> dict[str, Any]:
    return {"n_estimators": PAPER_N, "eta": PAPER_ETA, "depth": PAPER_DEPTH}


def run(args: argparse.Namespace) -> int:
    start, cpu_start = time.perf_counter(), time.process_time()
    if not args.families:
        args.families = list(PAPER_FAMILIES if args.paper_defaults else FAMILIES)
    data_dir, out = Path(args.data), Path(args.out)
    manifest = dataset.read_manifest(data_dir)
    joints = list(args.joints or manifest["joints"])
    arm = list(manifest["arm_joints"])
    unknown = [j for j in joints if j not in arm]
    if unknown:
        raise ConfigError(f"--joints {unknown} are not arm joints of {data_dir} ({', '.join(arm)})")
    if (out / models.CARD).exists():
        raise ConfigError(f"{out / models.CARD} exists: choose an empty --out directory")
    dt, latency = float(manifest["dt"]), int(manifest["latency_cycles"])
    offset = measurement_offset(latency)
    names = candidate_names(arm, INSTANT_KINDS) + [f"{j}.{k}" for j in joints for k in HISTORY]
    client = distributed.connect(args.dask) if args.dask else None
    if client is None:
        table, manifest = dataset.read_dataset(data_dir)
        X = feature_matrix(table, names, arm, dt, measurement_offset=offset)
        Y = np.column_stack([np.asarray(table[f"eps.{j}"], dtype=float) for j in joints])
        episode = np.asarray(table["episode"])
    else:
        X, Y, episode = distributed.arrays(client, data_dir, manifest, names, joints, offset)
    rows = int(X.shape[0])
    stride = max(1, math.ceil(rows / args.search_rows))
    Xs, Ys, Es = X[::stride], Y[::stride], episode[::stride]
    if client is not None:
        Xs, Ys, Es = (np.asarray(a) for a in client.compute([Xs, Ys, Es], sync=True))
    where = f"on the Dask cluster at {args.dask}" if client is not None else "here"
    _log(f"{rows} rows from {data_dir}; features for {len(names)} candidates, computed {where}")
    t_features = time.perf_counter() - start
    fold = folds(Es)
    lock = threading.Lock()  # one xgboost.dask training at a time on the cluster

    def final(ji: int) -> FinalFit:
        def fit(kind: str, cols: list[int], hyper: dict[str, Any]) -> models.JointModel:
            features = [names[c] for c in cols]
            if client is None:
                return models.fit(kind, X[:, cols], Y[:, ji], features, **hyper)
            hyper = {k: v for k, v in hyper.items() if k != "cuts"}  # Dask sketches its own
            with lock:
                return models.fit(kind, X[:, cols], Y[:, ji], features, client=client, **hyper)

        return fit

    meta = {
        "joints": joints,
        "arm_joints": arm,
        "dt": dt,
        "latency_cycles": latency,
        "delta_deg": args.delta,
        "dataset": {
            "rows": rows,
            "sha256": dataset_hash(data_dir, manifest),
            "path": str(data_dir),
            "sim": {k: v for k, v in manifest.get("sim", {}).items() if k != "file"},  # what ε depends on
        },
        "paper_defaults": bool(args.paper_defaults),
    }
    per_family: dict[str, dict[str, models.JointModel]] = {k: {} for k in args.families}
    analyses: dict[str, Any] = {}

    def one(joint: str) -> tuple[dict[str, models.JointModel], dict[str, Any], float]:
        t0, ji = time.perf_counter(), joints.index(joint)
        split = Split(Xs, Ys[:, ji], fold)
        fitted, analysis = train_joint(joint, joints, split, stride, names, args, final(ji))
        return fitted, analysis, time.perf_counter() - t0

    bar = tqdm(total=len(joints), desc="training", unit="joint", disable=args.no_progress)
    with ThreadPoolExecutor(max(1, args.jobs)) as pool:  # XGBoost and numpy release the GIL
        for joint, (fitted, analysis, seconds) in zip(joints, pool.map(one, joints), strict=True):
            for kind, m in fitted.items():
                per_family[kind][joint] = m
            analyses[joint] = analysis
            m0 = fitted[args.families[0]]
            cv = m0.cv or {}
            bar.update()
            _log(
                f"{joint}: {len(m0.features)} features, {m0.hyper}; CV RMSE {cv.get('rmse_deg', 0):.3f}°, "
                f"MAX {cv.get('max_deg', 0):.2f}°, FP@{args.delta}° {100 * cv.get('fp_rate', 0):.3f}% "
                f"({seconds:.1f} s; search on {analysis['search_rows']} rows, every "
                f"{analysis['search_stride']})"
            )
    bar.close()
    if not args.no_figures:  # matplotlib is not thread-safe: after the pool
        for joint in joints:
            _figures(out / "figures", joint, analyses[joint], args.delta)
    elapsed = time.perf_counter() - start
    timing = {
        "features_s": round(t_features, 2),
        "total_s": round(elapsed, 2),
        "cpu_s": round(time.process_time() - cpu_start, 2),
        "jobs": args.jobs,
        "nthread": args.nthread,
    }
    primary = args.families[0]
    for kind in args.families:
        extra = {"analysis": analyses, "timing": timing} if kind == primary else {"timing": timing}
        models.save(models.card_dir(out, kind, primary), per_family[kind], meta | extra)
    if client is not None:
        client.close()
    _log(f"wrote {', '.join(args.families)} models to {out} in {elapsed:.1f} s (features {t_features:.1f} s)")
    return 0
