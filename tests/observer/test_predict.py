"""The compiled fast path against XGBoost's own predictions, within 1e-6 rad on many rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xgboost as xgb

from taskqp_plugins.observer import models
from taskqp_plugins.observer.predict import JointModels, flatten


def _data(rows: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(rows, 8)) * np.array([3.0, 0.5, 20.0, 1.0, 2.0, 0.1, 5.0, 1.0])
    y = 0.03 * np.tanh(X[:, 0]) + 0.002 * X[:, 2] * np.sign(X[:, 1]) + 0.001 * rng.normal(size=rows)
    return X, y


def test_deep_ensembles_match_xgboost_on_many_rows() -> None:
    X, y = _data(20_000)
    Xtest, _ = _data(20_000, seed=1)
    Xtest[::97, 3] = np.nan  # missing values follow each node's default direction, as in XGBoost
    for depth, rounds, eta in ((8, 50, 0.3), (12, 100, 0.1), (3, 1, 1.0)):
        booster = xgb.train(models.xgb_params(depth, eta, 2), xgb.DMatrix(X, y), rounds)
        ours = JointModels(
            [f"f{i}" for i in range(8)], [([f"f{i}" for i in range(8)], None, 0.0, flatten(booster))]
        )
        expected = booster.predict(xgb.DMatrix(Xtest))
        assert np.max(np.abs(ours.predict(Xtest)[:, 0] - expected)) < 1e-6
        for row in Xtest[:100]:  # the per-step path the plugin calls
            assert abs(ours.predict_row(row)[0] - booster.inplace_predict(row[None])[0]) < 1e-6


def test_joints_with_different_features_share_one_row() -> None:
    """Each joint's trees index the union row; linear parts and intercepts add up per joint."""
    X, y = _data(10_000)
    names = [f"f{i}" for i in range(8)]
    a = models.fit("xgboost", X[:, [0, 2, 5]], y, ["f0", "f2", "f5"], n_estimators=30, depth=6)
    b = models.fit("linear+xgboost", X[:, [6, 1]], -y, ["f6", "f1"], n_estimators=20, depth=4)
    c = models.fit("linear", X[:, [3, 4]], y, ["f3", "f4"])
    d = models.fit("bias", X, y, [])
    compiled = models.compile_models([a, b, c, d], names)
    Xtest, _ = _data(5_000, seed=2)
    got = compiled.predict(Xtest)
    assert a.booster is not None and b.booster is not None and b.coef is not None and c.coef is not None
    want_a = a.booster.predict(xgb.DMatrix(Xtest[:, [0, 2, 5]]))
    want_b = Xtest[:, [6, 1]] @ b.coef + b.intercept + b.booster.predict(xgb.DMatrix(Xtest[:, [6, 1]]))
    want_c = Xtest[:, [3, 4]] @ c.coef + c.intercept
    assert np.max(np.abs(got[:, 0] - want_a)) < 1e-6
    assert np.max(np.abs(got[:, 1] - want_b)) < 1e-6
    assert np.max(np.abs(got[:, 2] - want_c)) < 1e-9
    assert np.all(got[:, 3] == np.mean(y))
    assert np.allclose(compiled.predict_row(Xtest[7]), got[7], atol=1e-12, rtol=0)


def test_saved_and_loaded_models_predict_the_same(tmp_path: Path) -> None:
    X, y = _data(5_000)
    fitted = {
        "J1": models.fit(
            "linear+xgboost", X[:, :3], y, ["a.qdot_d", "a.tau_d", "a.qddot_d"], n_estimators=10
        ),
        "J2": models.fit("tree", X[:, :2], -y, ["a.qdot_d", "a.tau_d"], depth=6),
    }
    meta = {
        "joints": ["J1", "J2"],
        "arm_joints": ["a"],
        "dt": 0.012,
        "latency_cycles": 1,
        "delta_deg": 2.5,
        "dataset": {"rows": 5000, "sha256": "0" * 64},
    }
    fitted["J2"].spread, fitted["J2"].spread_k = models.fit_spread(X[:, :2], np.abs(y)), 2.0
    for kind in ("linear+xgboost", "tree"):  # one family per card
        joint = "J1" if kind == "linear+xgboost" else "J2"
        models.save(tmp_path / kind, {joint: fitted[joint]}, meta | {"joints": [joint]})
        _, loaded = models.load(tmp_path / kind)
        cols = len(fitted[joint].features)
        assert np.array_equal(loaded[joint].predict(X[:, :cols]), fitted[joint].predict(X[:, :cols]))
    # the spread model rides along (its own file and sha256) and compiles beside ε_exp
    loaded_j2 = models.load(tmp_path / "tree")[1]["J2"]
    assert loaded_j2.spread_k == 2.0 and loaded_j2.spread is not None
    both = models.compile_models([loaded_j2], loaded_j2.features, spread=True).predict(X[:, :2])
    assert np.max(np.abs(both[:, 1] - fitted["J2"].spread.predict(xgb.DMatrix(X[:, :2])))) < 1e-6
    assert np.array_equal(models.spread_k([loaded_j2, fitted["J1"]]), [2.0, 0.0])
