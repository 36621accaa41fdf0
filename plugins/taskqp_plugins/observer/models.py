"""Model families of ε_exp and the model directory (``model_card.json`` + XGBoost native files).

Families (``kind``), each a fit of ε (rad) on a joint's features x:

* ``raw``: ε_exp = 0, the raw-threshold baseline; needs no file;
* ``bias``: a constant, the mean free-motion error;
* ``linear``: least squares b + w·x (the authors' earlier linear model);
* ``tree``: one regression tree (their RO-MAN 2018 method), grown by XGBoost (one round, η = 1, λ = 0);
* ``xgboost``: boosted trees (the paper's model, Sec. III-B);
* ``linear+xgboost``: beyond the paper: least squares first, boosted trees on its residual — the linear
  part extrapolates to speeds training never saw, the trees (fed history features) model backlash;
* ``xgboost+history``: beyond the paper: boosted trees on the paper's features plus the history of
  every monitored joint (which side of its backlash gap each gear sits on, the demand sustained), and
  a *spread* model: boosted trees on the same features predicting the |residual| the model itself
  left on held-out free motion. The threshold is max(δ, κ · spread): δ where free motion is
  predictable, higher where it is not (a link floating in its backlash gap with gravity balanced).

A model directory holds one family per card: ``MODELS/model_card.json`` (the family ``train`` was
asked for first, the paper's by default) and ``MODELS/<kind>/model_card.json`` for the others.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import xgboost as xgb
from pydantic import BaseModel, ConfigDict

from taskqp.errors import ConfigError
from taskqp.yamlio import validate
from taskqp_plugins.observer import distributed
from taskqp_plugins.observer.predict import Forest, JointModels, flatten

CARD = "model_card.json"
FORMAT = 1
Kind = Literal["raw", "bias", "linear", "tree", "xgboost", "linear+xgboost", "xgboost+history"]
KINDS: tuple[str, ...] = ("raw", "bias", "linear", "tree", "xgboost", "linear+xgboost", "xgboost+history")
TREE_KINDS = ("tree", "xgboost", "linear+xgboost", "xgboost+history")
BOOSTED_KINDS = ("xgboost", "linear+xgboost", "xgboost+history")
LINEAR_KINDS = ("bias", "linear", "linear+xgboost")  # kinds whose card has a "linear" part


# -- the card ---------------------------------------------------------------------------------------
class LinearPart(BaseModel):
    model_config = ConfigDict(extra="forbid")
    coef: list[float]  # rad per feature unit, in "features" order (empty for "bias")
    intercept: float  # rad


class CVMetrics(BaseModel):
    model_config = ConfigDict(extra="allow")
    rmse_deg: float
    max_deg: float
    fp_rate: float  # fraction of validation samples with |ε − ε_exp| ≥ δ


class SpreadPart(BaseModel):
    """The expected free-motion |r| (rad) on the joint's own features: threshold max(δ, k · spread)."""

    model_config = ConfigDict(extra="forbid")
    file: str  # XGBoost native file, relative to the card
    sha256: str
    k: float  # κ, the spread's multiple that the threshold reaches
    hyper: dict[str, Any] = {}


class JointEntry(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Kind
    features: list[str]
    file: str | None = None  # XGBoost native (UBJSON) file, relative to the card
    sha256: str | None = None  # of ``file``: a truncated or altered file is refused
    linear: LinearPart | None = None
    hyper: dict[str, Any] = {}
    cv: CVMetrics | None = None
    spread: SpreadPart | None = None


class DatasetRef(BaseModel):
    model_config = ConfigDict(extra="allow")
    rows: int
    sha256: str  # of the manifest and the shards' names and sizes, see :func:`dataset_hash`


class ModelCard(BaseModel):
    model_config = ConfigDict(extra="allow")  # analysis summaries ride along
    format: Literal[1]
    joints: list[str]
    arm_joints: list[str]  # order of the vectors the FeatureBuilder is fed
    dt: float  # s
    latency_cycles: int
    delta_deg: float
    dataset: DatasetRef
    models: dict[str, JointEntry]


# -- fitted models ----------------------------------------------------------------------------------
@dataclass
class JointModel:
    """One joint's fitted ε_exp model."""

    kind: str
    features: list[str]
    coef: np.ndarray | None = None  # rad per feature unit
    intercept: float = 0.0  # rad
    booster: xgb.Booster | None = None
    hyper: dict[str, Any] = field(default_factory=dict)
    cv: dict[str, float] | None = None
    spread: xgb.Booster | None = None  # expected |r| (rad) on the same features, see SpreadPart
    spread_k: float = 0.0
    spread_hyper: dict[str, Any] = field(default_factory=dict)

    def compiled(self) -> JointModels:
        return compile_models([self], self.features)

    def predict(self, X: np.ndarray) -> np.ndarray:
        """ε_exp (rad) for rows of this model's own features (the runtime's compiled path)."""
        return self.compiled().predict(X)[:, 0]

    def predict_batch(self, X: np.ndarray) -> np.ndarray:
        """ε_exp (rad) by XGBoost's own predictor: the reference the compiled path matches, and faster
        on many rows (training's cross-validation)."""
        out = np.full(len(X), self.intercept)
        if self.coef is not None and len(self.coef):
            out += X @ self.coef
        if self.booster is not None:
            out += self.booster.inplace_predict(X)
        return out


def compile_models(
    models: Sequence[JointModel], union: Sequence[str], *, spread: bool = False
) -> JointModels:
    """Every model in one compiled evaluator over the union feature row ``union``: outputs ε_exp per
    model and, with ``spread``, then the spread per model (rad; 0 for a model without one)."""
    parts: list[tuple[Sequence[str], np.ndarray | None, float, Forest | None]] = [
        (m.features, m.coef, m.intercept, flatten(m.booster) if m.booster is not None else None)
        for m in models
    ]
    if spread:
        parts += [(m.features, None, 0.0, flatten(m.spread) if m.spread else None) for m in models]
    return JointModels(union, parts)


def spread_k(models: Sequence[JointModel]) -> np.ndarray:
    """κ per model (0 without a spread model: the threshold is δ)."""
    return np.array([m.spread_k if m.spread is not None else 0.0 for m in models])


# Small: 20 trees of depth 5 cost ~1 µs a step beside ε_exp's 400 of depth 8 (50 of depth 6: ~10 µs) and
# placed the threshold as well on validation free motion (3.56× against 3.67× below the paper at 1°).
SPREAD_N, SPREAD_ETA, SPREAD_DEPTH, SPREAD_MIN_CHILD = 20, 0.25, 5, 20  # min_child_weight: ≥ 20 rows a leaf
SPREAD_HYPER = {
    "n_estimators": SPREAD_N,
    "eta": SPREAD_ETA,
    "max_depth": SPREAD_DEPTH,
    "min_child_weight": SPREAD_MIN_CHILD,
}


def fit_spread(
    X: np.ndarray, abs_residual: np.ndarray, *, nthread: int = 1, cuts: xgb.QuantileDMatrix | None = None
) -> xgb.Booster:
    """The spread model (:data:`SPREAD_HYPER`): boosted trees of |r| (rad: held-out residuals of the
    joint's own model, so that it learns where free motion is unpredictable, not where it was fitted) on
    X. Squared error: the conditional mean of |r|, which κ scales."""
    params = xgb_params(SPREAD_DEPTH, SPREAD_ETA, nthread) | {"min_child_weight": SPREAD_MIN_CHILD}
    dm = xgb.QuantileDMatrix(X, abs_residual, nthread=nthread, ref=cuts)
    return xgb.train(params, dm, SPREAD_N)


def xgb_params(depth: int, eta: float, nthread: int, seed: int = 0) -> dict[str, Any]:
    return {
        "objective": "reg:squarederror",
        "tree_method": "hist",
        "max_depth": depth,
        "eta": eta,
        "nthread": nthread,
        "seed": seed,
    }


def fit(
    kind: str,
    X: Any,
    y: Any,
    features: Sequence[str],
    *,
    n_estimators: int = 50,
    eta: float = 0.3,
    depth: int = 8,
    nthread: int = 1,
    cuts: xgb.QuantileDMatrix | None = None,
    client: Any = None,
) -> JointModel:
    """Fit one family on rows X (features in ``features`` order) and targets y (rad): numpy arrays,
    or Dask arrays on the cluster of ``client`` (a ``distributed.Client``, :mod:`.distributed`).
    ``cuts``: a QuantileDMatrix of a sample of the same features whose histogram bins to reuse
    (sketching the quantiles costs more than the fit on a few tens of thousands of rows)."""
    features = list(features)
    if kind == "raw":
        return JointModel("raw", [])
    if kind == "bias":
        return JointModel("bias", [], np.zeros(0), float(y.mean()))
    coef, intercept = None, 0.0
    target = y
    if kind in ("linear", "linear+xgboost"):
        if client is None:
            A = np.column_stack([X, np.ones(len(X))])
            sol, *_ = np.linalg.lstsq(A, y, rcond=None)
        else:
            import dask.array as da

            A = da.hstack([X, da.ones((X.shape[0], 1), chunks=(X.chunks[0], 1))])
            sol = distributed.lstsq(A, y)
        coef, intercept = sol[:-1], float(sol[-1])
        if kind == "linear":
            return JointModel("linear", features, coef, intercept)
        target = y - A @ sol
    if kind == "tree":  # one tree, fully weighted, unregularized: a plain regression tree
        params = xgb_params(depth, 1.0, nthread) | {"lambda": 0.0}
        rounds = 1
        hyper: dict[str, Any] = {"max_depth": depth}
    elif kind in BOOSTED_KINDS:
        params = xgb_params(depth, eta, nthread)
        rounds = n_estimators
        hyper = {"n_estimators": n_estimators, "eta": eta, "max_depth": depth}
    else:
        raise ConfigError(f"unknown model kind {kind!r} (known: {', '.join(KINDS)})")
    if client is None:
        booster = xgb.train(params, xgb.QuantileDMatrix(X, target, nthread=nthread, ref=cuts), rounds)
    else:
        booster = distributed.train(client, params, X, target, rounds)
    return JointModel(kind, features, coef, intercept, booster, hyper)


# -- the directory ----------------------------------------------------------------------------------
def card_dir(models_dir: str | Path, kind: str, primary: str) -> Path:
    """Where the card of ``kind`` lives: the directory itself for the primary family."""
    return Path(models_dir) if kind == primary else Path(models_dir) / kind


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save(directory: str | Path, models: dict[str, JointModel], meta: dict[str, Any]) -> Path:
    """Write the card and the boosters of one family; ``meta`` fills the card's other keys."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    entries: dict[str, Any] = {}
    for joint, m in models.items():
        entry: dict[str, Any] = {"kind": m.kind, "features": m.features, "hyper": m.hyper, "cv": m.cv}
        if m.booster is not None:
            name = f"{joint}.ubj"
            m.booster.save_model(str(directory / name))
            entry |= {"file": name, "sha256": _sha256(directory / name)}
        if m.spread is not None:
            name = f"{joint}.spread.ubj"
            m.spread.save_model(str(directory / name))
            entry["spread"] = {
                "file": name, "sha256": _sha256(directory / name), "k": m.spread_k, "hyper": m.spread_hyper
            }  # fmt: skip
        if m.kind in LINEAR_KINDS:
            coef = [] if m.coef is None else [float(c) for c in m.coef]
            entry["linear"] = {"coef": coef, "intercept": m.intercept}
        entries[joint] = entry
    card = {"format": FORMAT, **meta, "models": entries}
    validate(ModelCard, card, file=str(directory / CARD))  # never write a card we would refuse
    tmp = directory / f".{CARD}.tmp"
    tmp.write_text(json.dumps(card, indent=1) + "\n")
    tmp.replace(directory / CARD)
    return directory / CARD


def read_card(directory: str | Path) -> ModelCard:
    path = Path(directory) / CARD
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError("no model card (train one with `taskqp observer train`)", file=str(path)) from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"not JSON ({exc.msg}, line {exc.lineno})", file=str(path)) from None
    card = validate(ModelCard, data, file=str(path))
    for joint, entry in card.models.items():
        loc = ("models", joint)
        if entry.kind in TREE_KINDS and entry.file is None:
            raise ConfigError(f"kind {entry.kind!r} needs a 'file'", file=str(path), loc=loc)
        if entry.kind in LINEAR_KINDS and entry.linear is None:
            raise ConfigError(f"kind {entry.kind!r} needs a 'linear' part", file=str(path), loc=loc)
        if entry.linear is not None and len(entry.linear.coef) != (
            0 if entry.kind == "bias" else len(entry.features)
        ):
            raise ConfigError(
                f"{len(entry.linear.coef)} coefficients for {len(entry.features)} features",
                file=str(path),
                loc=(*loc, "linear", "coef"),
            )
    missing = [j for j in card.joints if j not in card.models]
    if missing:
        raise ConfigError(f"no model for joints {missing}", file=str(path), loc=("models",))
    return card


def load(directory: str | Path) -> tuple[ModelCard, dict[str, JointModel]]:
    """The card and its fitted models; any unreadable, altered or mismatched file is a ConfigError."""
    directory = Path(directory)
    card = read_card(directory)
    out: dict[str, JointModel] = {}
    for joint in card.joints:
        entry = card.models[joint]
        booster = None
        if entry.file is not None:
            booster = _booster(directory, entry.file, entry.sha256, len(entry.features))
        spread = None
        if entry.spread is not None:
            spread = _booster(directory, entry.spread.file, entry.spread.sha256, len(entry.features))
        lin = entry.linear
        coef = np.asarray(lin.coef) if lin is not None else None
        intercept = lin.intercept if lin is not None else 0.0
        out[joint] = JointModel(
            entry.kind,
            list(entry.features),
            coef,
            intercept,
            booster,
            dict(entry.hyper),
            entry.cv.model_dump() if entry.cv is not None else None,
            spread,
            entry.spread.k if entry.spread is not None else 0.0,
            dict(entry.spread.hyper) if entry.spread is not None else {},
        )
    return card, out


def _booster(directory: Path, file: str, sha256: str | None, n_features: int) -> xgb.Booster:
    path = directory / file
    where = {"file": str(path)}
    if not path.is_file():
        raise ConfigError(f"model file missing (named by {directory / CARD})", **where)
    if sha256 is not None and _sha256(path) != sha256:
        raise ConfigError("model file does not match its sha256 in the card (truncated?)", **where)
    try:
        booster = xgb.Booster(model_file=str(path))
    except xgb.core.XGBoostError as exc:
        reason = str(exc).strip().splitlines()[0][:200]
        raise ConfigError(f"not a readable XGBoost model: {reason}", **where) from None
    if booster.num_features() != n_features:
        raise ConfigError(
            f"the model uses {booster.num_features()} features, the card lists {n_features}", **where
        )
    return booster


def families(models_dir: str | Path) -> dict[str, Path]:
    """kind → card directory, for every family under ``models_dir`` (the primary one first)."""
    root = Path(models_dir)
    primary = read_card(root)
    kinds: dict[str, Path] = {primary.models[primary.joints[0]].kind: root}
    for sub in sorted(root.iterdir()):
        if (sub / CARD).is_file():
            card = read_card(sub)
            kinds.setdefault(card.models[card.joints[0]].kind, sub)
    return kinds
