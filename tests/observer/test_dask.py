"""``taskqp observer train --dask``: XGBoost's own Dask integration on a real local two-worker cluster
(separate worker processes), against the same training run without Dask."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from dask.utils import key_split
from distributed import Client, LocalCluster, get_task_stream

from taskqp_plugins.observer import dataset, models
from taskqp_plugins.observer.features import feature_matrix
from tests.observer.pipeline import taskqp

FAMILIES = ("xgboost", "xgboost+history", "linear")
JOINTS = ("LShoulderPitch", "LElbowRoll")


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """80 s of free motion from two collector workers: two streams, one per Dask worker."""
    out = tmp_path_factory.mktemp("dask") / "data"
    taskqp("observer", "collect", "--out", str(out), "--duration", "80", "--workers", "2", "--seed", "7")
    return out


@pytest.fixture(scope="module")
def cluster() -> Iterator[tuple[LocalCluster, Client]]:
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c,
        Client(c) as client,
    ):
        yield c, client


def _train(data: Path, out: Path, *extra: str) -> None:
    args = ("--paper-defaults", "--joints", *JOINTS, "--families", *FAMILIES, "--no-figures")
    taskqp("observer", "train", str(data), "--out", str(out), "--no-progress", *args, *extra)


def test_dask_training_uses_both_workers_and_matches_local_training(
    data: Path, cluster: tuple[LocalCluster, Client], tmp_path: Path
) -> None:
    c, client = cluster
    with get_task_stream(client) as stream:
        _train(data, tmp_path / "dask", "--dask", c.scheduler_address)
    _train(data, tmp_path / "local")
    workers: dict[str, set[str]] = {}
    for task in stream.data:
        workers.setdefault(key_split(task["key"]), set()).add(task["worker"])
    # each stream's features were computed on its own worker (key_split drops the underscore), and
    # xgboost.dask ran its training function (``fn`` tasks) on both workers, which held the rows
    assert len(workers["stream"]) == 2 and len(workers["fn"]) == 2, workers

    table, manifest = dataset.read_dataset(data)
    card_dask = json.loads((tmp_path / "dask" / models.CARD).read_text())
    card_local = json.loads((tmp_path / "local" / models.CARD).read_text())
    assert card_dask["dataset"] == card_local["dataset"] and card_dask["dataset"]["rows"] == table.num_rows
    # the search runs on the same gathered rows: the same importances, features and CV metrics
    assert card_dask["analysis"] == card_local["analysis"]
    for kind in FAMILIES:
        _, fit_dask = models.load(models.card_dir(tmp_path / "dask", kind, FAMILIES[0]))
        _, fit_local = models.load(models.card_dir(tmp_path / "local", kind, FAMILIES[0]))
        for joint in JOINTS:
            a, b = fit_dask[joint], fit_local[joint]
            assert a.features == b.features and a.cv == b.cv
            X = feature_matrix(
                table, a.features, manifest["arm_joints"], manifest["dt"], measurement_offset=2
            )
            eps = np.asarray(table[f"eps.{joint}"])
            rmse = {name: _rmse(eps - m.predict(X)) for name, m in (("dask", a), ("local", b))}
            if kind == "linear":  # least squares is least squares: tall-skinny QR or LAPACK
                np.testing.assert_allclose(a.coef, b.coef, rtol=1e-6, atol=1e-9)
                assert a.intercept == pytest.approx(b.intercept, abs=1e-9)
            else:  # distributed quantile sketch: other bins, an equally good fit
                assert a.booster is not None and b.booster is not None
                rounds = a.booster.num_boosted_rounds()
                assert rounds == b.booster.num_boosted_rounds() == a.hyper["n_estimators"]
                assert rmse["dask"] <= 1.1 * rmse["local"], (kind, joint, rmse)
            assert rmse["dask"] < 0.5 * _rmse(eps), (kind, joint, rmse)


def _rmse(x: Any) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def test_no_scheduler_is_a_one_line_error(data: Path, tmp_path: Path) -> None:
    out = str(tmp_path / "m")
    result = taskqp("observer", "train", str(data), "--out", out, "--dask", "tcp://127.0.0.1:9", check=False)
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "--dask tcp://127.0.0.1:9: no Dask scheduler answers" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
