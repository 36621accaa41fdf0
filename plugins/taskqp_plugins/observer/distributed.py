"""Training past one machine: ``taskqp observer train DIR --dask ADDRESS`` (the ``taskqp[dask]`` extra).

The dataset stays where it is: each Dask worker reads one collector worker's shards (a *stream*: its
shards in order, through which the features' history runs) and computes that stream's features with
the one feature path (:func:`~taskqp_plugins.observer.features.feature_matrix`), so the rows are those
a local run computes. The search and the cross-validation run on every s-th row, gathered to the
client (as locally: ``--search-rows``); the final models, on every row, go through XGBoost's own Dask
integration (``xgboost.dask``) and, for the linear parts, ``dask.array``'s least squares. Every Dask
worker must read DIR at the same path (a shared file system). Collect with at least as many workers
as the cluster has: a stream is the unit of distribution.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from taskqp.errors import ConfigError
from taskqp_plugins.observer.features import feature_matrix

EXTRA = "pip install 'taskqp[dask]'"


def connect(address: str) -> Any:
    """A ``distributed.Client`` on the scheduler at ``address``; a one-line error if it cannot be."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(f"--dask needs Dask's distributed scheduler: {EXTRA}") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"--dask {address}: no Dask scheduler answers ({exc})") from None


def _stream(
    directory: str,
    files: list[str],
    names: list[str],
    arm: list[str],
    joints: list[str],
    dt: float,
    offset: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One stream's features, ε of the monitored joints and episode ids (runs on a Dask worker)."""
    table = pa.concat_tables([pq.read_table(Path(directory) / f) for f in files])
    X = feature_matrix(table, names, arm, dt, measurement_offset=offset)
    Y = np.column_stack([np.asarray(table[f"eps.{j}"], dtype=np.float64) for j in joints])
    return X, Y, np.asarray(table["episode"], dtype=np.int64)


def arrays(
    client: Any,
    directory: Path,
    manifest: dict[str, Any],
    names: list[str],
    joints: list[str],
    offset: int,
) -> tuple[Any, Any, Any]:
    """Features (rows × names), ε (rows × joints) and episode ids as Dask arrays held by the workers,
    one chunk per stream, rows in :func:`~taskqp_plugins.observer.dataset.read_dataset`'s order."""
    import dask
    import dask.array as da

    shards = sorted(manifest["shards"], key=lambda s: (s["worker"], s["index"]))
    if not shards:
        raise ConfigError(f"{directory}: the dataset has no shards yet")
    streams: dict[int, list[dict[str, Any]]] = {}
    for s in shards:
        streams.setdefault(int(s["worker"]), []).append(s)
    args = (list(manifest["arm_joints"]), joints, float(manifest["dt"]), offset)
    parts: list[tuple[Any, Any, Any]] = []
    for entries in streams.values():
        rows = sum(int(s["rows"]) for s in entries)
        X, Y, E = dask.delayed(_stream, nout=3, pure=True)(
            str(directory.resolve()), [s["file"] for s in entries], names, *args
        )
        parts.append(
            (
                da.from_delayed(X, (rows, len(names)), np.float64),
                da.from_delayed(Y, (rows, len(joints)), np.float64),
                da.from_delayed(E, (rows,), np.int64),
            )
        )
    X, Y, E = (da.concatenate([p[i] for p in parts]) for i in range(3))
    X, Y, E = client.persist([X, Y, E])
    return X, Y, E


def lstsq(A: Any, y: Any) -> np.ndarray:
    """Least squares of a tall Dask array (tall-and-skinny QR on the workers)."""
    import dask.array as da

    sol, *_ = da.linalg.lstsq(A.rechunk({1: -1}), y)
    return np.asarray(sol.compute())


def train(client: Any, params: dict[str, Any], X: Any, y: Any, rounds: int) -> Any:
    """``xgboost.dask.train`` on the workers' rows; the fitted ``xgboost.Booster``."""
    import xgboost.dask as dxgb

    dtrain = dxgb.DaskQuantileDMatrix(client, X, y)
    return dxgb.train(client, params, dtrain, rounds, verbose_eval=False)["booster"]
