"""Cost of the contact observer per control step, 4 joints, in a running controller (kinematic robot).

Prints median and p99 (µs) of: the whole ``contact_observer.after`` (features + prediction + residual),
the FeatureBuilder push alone, the compiled prediction alone, and, for reference, one
``Booster.inplace_predict`` per joint (what the compiled path replaces).

    python benchmarks/observer_step.py MODELS [--kind xgboost] [--steps 3000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from taskqp_plugins.observer import models


def stats(samples: list[float]) -> str:
    a = np.asarray(samples)
    return f"median {np.median(a):7.1f}  p99 {np.percentile(a, 99):7.1f} µs"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("models")
    parser.add_argument("--kind", default="xgboost")
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    config = ControllerConfig.model_validate(
        {
            "robot": "pepper",
            "tasks": [{"type": "posture", "stiffness": 20.0}],
            "constraints": [{"type": "joint_limits"}],
            "plugins": [
                {
                    "type": "random_posture",
                    "joints": ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"],
                },
                {"type": "contact_observer", "models": args.models, "kind": args.kind},
            ],
        }
    )
    ctrl = Controller(config)
    ctrl.start()
    observer = ctrl.plugins[1]
    builder, compiled = observer.builder, observer.compiled  # type: ignore[attr-defined]
    _, fitted = models.load(models.families(args.models)[args.kind])
    boosters = [
        (fitted[j].booster, [compiled.feature_names.index(n) for n in fitted[j].features])
        for j in observer.joints
    ]  # type: ignore[attr-defined]
    after, push, predict, native = [], [], [], []
    arm = observer._arm  # type: ignore[attr-defined]
    for _ in range(args.steps):
        ctrl.step()
        after.append(ctrl.timings["after"])
        t0 = time.perf_counter_ns()
        row = builder.push(
            ctrl.q_d[arm], ctrl.qdot_d[arm], ctrl.qddot_d[arm], ctrl.tau_d[arm], ctrl.q_measured[arm]
        )
        t1 = time.perf_counter_ns()
        compiled.predict_row(row)
        t2 = time.perf_counter_ns()
        for b, cols in boosters:
            if b is not None:
                b.inplace_predict(row[cols][None])
        t3 = time.perf_counter_ns()
        push.append((t1 - t0) * 1e-3)
        predict.append((t2 - t1) * 1e-3)
        native.append((t3 - t2) * 1e-3)
    ctrl.stop()
    joints = observer.joints  # type: ignore[attr-defined]
    print(f"{args.kind}, {len(joints)} joints, {len(compiled.feature_names)} features, {args.steps} steps")
    print(f"  contact_observer.after          {stats(after)}")
    print(f"  FeatureBuilder.push             {stats(push)}")
    print(f"  compiled prediction (numba)     {stats(predict)}")
    print(f"  Booster.inplace_predict × joints {stats(native)}")


if __name__ == "__main__":
    main()
