"""``taskqp observer train`` end to end on a small real dataset, and its cross-validation pieces."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import xgboost as xgb

from taskqp_plugins.observer import dataset, models
from taskqp_plugins.observer.features import feature_matrix
from taskqp_plugins.observer.train import (
    SPREAD_K,
    choose_count,
    choose_depth,
    choose_grid,
    error_stats,
    folds,
)
from tests.observer.pipeline import JOINTS, taskqp, train_data, trained_models


def test_folds_keep_episodes_whole_and_balanced() -> None:
    episode = np.repeat([0, 1, 2, 3, 4, 5, 6, 7], [100, 100, 100, 100, 50, 50, 200, 100])
    f = folds(episode)
    for e in np.unique(episode):
        assert len(set(f[episode == e])) == 1
    assert set(f) == {0, 1, 2, 3} and np.all(np.diff(f) >= 0)
    short = folds(np.zeros(10, int))  # one episode: contiguous row blocks
    assert list(short) == [0, 0, 0, 1, 1, 2, 2, 2, 3, 3]
    # one episode longer than a fold (as after drops early in a run): row blocks, no fold left empty
    long = folds(np.repeat([0, 1, 2, 3, 4], [120, 100, 20, 60, 700]))
    assert np.bincount(long).tolist() == [250, 250, 250, 250] and np.all(np.diff(long) >= 0)


def test_error_stats_on_known_residuals() -> None:
    r = np.radians(np.array([1.0, -1.0, 3.0, -2.5, 0.0]))
    st = error_stats(r, math.radians(2.5))
    assert st["rmse_deg"] == pytest.approx(math.sqrt((1 + 1 + 9 + 6.25) / 5))
    assert st["max_deg"] == pytest.approx(3.0)
    assert st["fp_rate"] == pytest.approx(2 / 5)  # |r| ≥ δ counts, as in the paper


def test_choices_follow_the_stated_rules() -> None:
    assert choose_count([3.0, 2.0, 1.5, 1.04, 1.0, 1.2]) == 4  # within 5 % of the best MAX
    curves = {0.1: np.linspace(1.0, 0.5, 200), 0.3: np.r_[np.linspace(1.0, 0.51, 25), np.full(175, 0.51)]}
    assert choose_grid(curves) == (25, 0.3)  # smallest N within 0.02° of the best
    sweep = {
        4: {"fp_rate": 0.01, "max_deg": 3.0},
        8: {"fp_rate": 0.001, "max_deg": 2.0},
        10: {"fp_rate": 0.001, "max_deg": 2.0},
    }
    assert choose_depth(sweep) == 8


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return trained_models(tmp_path_factory)


def test_full_search_writes_models_card_and_figures(
    trained: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    card, fitted = models.load(trained)
    assert card.joints == list(JOINTS)
    data = train_data(tmp_path_factory)
    table, manifest = dataset.read_dataset(data)
    assert card.dataset.rows == table.num_rows and card.latency_cycles == manifest["latency_cycles"]
    analysis = json.loads((trained / models.CARD).read_text())["analysis"]
    for joint in JOINTS:
        m, a = fitted[joint], analysis[joint]
        assert m.kind == "xgboost" and m.booster is not None
        # the chosen count is the rule's choice on the curve the search measured, features by importance
        assert len(m.features) == a["feature_count"]["chosen"] == choose_count(a["feature_count"]["max_deg"])
        ranked = sorted(a["importance"], key=lambda n: a["importance"][n], reverse=True)
        assert m.features == ranked[: len(m.features)]
        assert m.hyper["max_depth"] == a["depth"]["chosen"]
        assert (m.hyper["n_estimators"], m.hyper["eta"]) == choose_grid(
            {float(e): np.asarray(c) for e, c in a["grid"]["rmse_deg"].items()}
        )
        for fig in ("importance", "features", "grid", "depth"):
            assert (trained / "figures" / f"{joint}-{fig}.png").read_bytes()[:4] == b"\x89PNG"
        # the model explains the free-motion error: its residual is far below the raw error
        X = feature_matrix(table, m.features, manifest["arm_joints"], manifest["dt"])
        eps = np.asarray(table[f"eps.{joint}"])
        residual = eps - m.predict(X)
        assert np.sqrt(np.mean(residual**2)) < 0.5 * np.sqrt(np.mean(eps**2))
        # what the card's XGBoost file holds is what the compiled path evaluates
        assert np.max(np.abs(m.predict(X) - m.booster.predict(xgb.DMatrix(X)))) < 1e-6
        assert 0.0 <= m.cv["fp_rate"] <= 1.0 and m.cv["rmse_deg"] > 0  # type: ignore[index]
    for kind in ("linear", "tree", "bias", "linear+xgboost", "xgboost+history"):
        sub_models = models.load(trained / kind)[1]
        assert all(sub_models[j].kind == kind for j in JOINTS)
    beyond = models.load(trained / "linear+xgboost")[1]
    assert any("tau_sign_mean" in n for n in beyond[JOINTS[0]].features)
    # xgboost+history: the paper's features, then its own history and the other joint's
    history = models.load(trained / "xgboost+history")[1]
    for joint, other in (JOINTS, JOINTS[::-1]):
        m = history[joint]
        assert m.features[: len(fitted[joint].features)] == fitted[joint].features
        assert f"{joint}.tau_impulse" in m.features and f"{other}.tau_d_ema" in m.features
        assert f"{other}.tau_impulse" not in m.features
        assert m.hyper == {"n_estimators": 100, "eta": 0.15, "max_depth": 8}
        # its spread: the held-out |r| of its own cross-validation, learned on the same features
        assert m.spread is not None and m.spread_k == SPREAD_K and m.spread.num_features() == len(m.features)
        X = feature_matrix(table, m.features, manifest["arm_joints"], manifest["dt"])
        spread = m.spread.predict(xgb.DMatrix(X))
        cv_rmse = math.radians(m.cv["rmse_deg"])  # type: ignore[index]
        assert 0.2 * cv_rmse < np.mean(spread) < cv_rmse  # a mean |r| is below the RMSE of the same r
        compiled = models.compile_models([m], m.features, spread=True).predict(X)
        assert np.max(np.abs(compiled[:, 1] - spread)) < 1e-6
    assert all(m.spread is None for m in fitted.values())  # the paper's model has none


def test_paper_defaults_skip_the_search(tmp_path_factory: pytest.TempPathFactory, tmp_path: Path) -> None:
    data = train_data(tmp_path_factory)
    out = tmp_path / "paper"
    taskqp(
        "observer",
        "train",
        str(data),
        "--out",
        str(out),
        "--paper-defaults",
        "--joints",
        "LElbowYaw",
        "--no-figures",
    )
    # the paper's analysis: its model and the baselines, not the beyond-paper families
    assert list(models.families(out)) == ["xgboost", "bias", "linear", "tree"]
    fitted = models.load(out)[1]
    m = fitted["LElbowYaw"]
    assert len(m.features) == 6 and m.hyper == {"n_estimators": 50, "eta": 0.3, "max_depth": 8}
    assert m.booster is not None and m.booster.num_boosted_rounds() == 50
    assert "feature_count" not in json.loads((out / models.CARD).read_text())["analysis"]["LElbowYaw"]
    # an existing card is never overwritten
    again = taskqp("observer", "train", str(data), "--out", str(out), "--paper-defaults", check=False)
    assert again.returncode == 2 and again.stderr.count("\n") == 1 and "exists" in again.stderr
    assert models.load(out)[1]["LElbowYaw"].features == m.features


def test_unknown_joint_is_a_one_line_error(tmp_path_factory: pytest.TempPathFactory, tmp_path: Path) -> None:
    data = train_data(tmp_path_factory)
    result = taskqp(
        "observer", "train", str(data), "--out", str(tmp_path / "m"), "--joints", "Nose", check=False
    )
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and "Nose" in result.stderr
