"""QP backends on the same problems: a case's recorded QPs, in order, through taskqp's solver layer.

``proxsuite`` is the persistent, warm-started object; ``qpsolvers:proxqp`` the same library created
anew every call (one-shot); ``daqp`` the native warm-started adapter; ``quadprog`` and ``osqp``
through qpsolvers. Each answer is compared with the controller's own solution.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from taskqp.bench.cases import CaseRun
from taskqp.errors import ConfigError
from taskqp.solver.backends import make_backend

BACKENDS = {
    "proxsuite": "proxsuite",
    "proxsuite_one_shot": "qpsolvers:proxqp",
    "daqp": "daqp",
    "quadprog": "qpsolvers:quadprog",
    "osqp": "qpsolvers:osqp",
}


def measure_backends(run: CaseRun) -> dict[str, dict[str, Any]]:
    """Per backend: median/p99/max µs per solve, failed solves, largest gap to the controller's q̈."""
    problems, reference = run.recording.problems, run.recording.qddot
    out: dict[str, dict[str, Any]] = {}
    for label, name in BACKENDS.items():
        config = run.config.solver.model_copy(update={"backend": name})
        try:
            backend = make_backend(config, problems[0].n, problems[0].m)
        except ConfigError as exc:  # the library is not installed
            out[label] = {"error": str(exc)}
            continue
        times, failed, gap = np.zeros(len(problems)), 0, 0.0
        for k, problem in enumerate(problems):
            t0 = time.perf_counter_ns()
            with warnings.catch_warnings():  # qpsolvers warns that osqp converts to sparse: its cost counts
                warnings.simplefilter("ignore")
                result = backend.solve(problem)
            times[k] = (time.perf_counter_ns() - t0) * 1e-3
            if result.ok and run.recording.solved[k]:
                x = np.clip(result.x, problem.lower, problem.upper)
                gap = max(gap, float(np.max(np.abs(x - reference[k]))))
            if not result.ok:
                failed += 1
        out[label] = {
            "median_us": float(np.median(times)),
            "p99_us": float(np.percentile(times, 99)),
            "max_us": float(np.max(times)),
            "failed": failed,
            "max_gap": gap,  # rad/s²
        }
    return out
