"""Speed-up of ``taskqp observer train --dask``'s final fits with 1 and 2 Dask workers.

Fits every monitored joint's ``xgboost+history`` model (the features and hyperparameters of a trained
card) on all rows of a dataset through ``xgboost.dask`` on a ``LocalCluster`` of K single-threaded
worker processes, K = 1, 2, 1, 2 (alternated, so that a change of load shows), then the same fits
without Dask on one thread. Prints wall times (s).

    python benchmarks/observer_dask.py DATA MODELS   # MODELS: a directory with xgboost+history
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np
from distributed import Client, LocalCluster, wait

from taskqp_plugins.observer import dataset, distributed, models, train
from taskqp_plugins.observer.features import (
    INSTANT_KINDS,
    candidate_names,
    feature_matrix,
    measurement_offset,
)

KIND = "xgboost+history"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data")
    parser.add_argument("models")
    args = parser.parse_args()
    data = Path(args.data)
    manifest = dataset.read_manifest(data)
    arm, joints, dt = manifest["arm_joints"], manifest["joints"], float(manifest["dt"])
    offset = measurement_offset(int(manifest["latency_cycles"]))
    names = candidate_names(arm, INSTANT_KINDS) + [f"{j}.{k}" for j in joints for k in train.HISTORY]
    card = models.read_card(models.families(args.models)[KIND])
    hyper = {k: v for k, v in card.models[joints[0]].hyper.items() if k != "max_depth"}
    hyper["depth"] = card.models[joints[0]].hyper["max_depth"]
    for workers in (1, 2, 1, 2):
        with (
            LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            ) as cluster,
            Client(cluster) as client,
        ):
            t0 = time.perf_counter()
            X, Y, _ = distributed.arrays(client, data, manifest, names, joints, offset)
            wait([X, Y])  # persisted: the features are computed on the workers now
            t1 = time.perf_counter()
            for i, joint in enumerate(joints):
                features = card.models[joint].features
                cols = [names.index(n) for n in features]
                models.fit(KIND, X[:, cols], Y[:, i], features, client=client, **hyper)
            fits = time.perf_counter() - t1
            print(f"{workers} worker(s): features {t1 - t0:.1f} s, final fits {fits:.1f} s")
    table, _ = dataset.read_dataset(data)
    Xl = feature_matrix(table, names, arm, dt, measurement_offset=offset)
    t1 = time.perf_counter()
    for joint in joints:
        features = card.models[joint].features
        cols = [names.index(n) for n in features]
        models.fit(KIND, Xl[:, cols], np.asarray(table[f"eps.{joint}"]), features, **hyper)
    print(f"without Dask, one thread: final fits {time.perf_counter() - t1:.1f} s")


if __name__ == "__main__":
    main()
