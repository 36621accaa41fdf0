"""QP backends. This is the only module that knows QP libraries.

* ``proxsuite`` (default): one persistent ``proxsuite.proxqp.dense.QP`` created at start, updated
  and warm-started every step (a kept object: ~30 µs for 7 variables, against ~130 µs when
  ``qpsolvers.solve_qp`` re-creates it every call).
* any other name: that qpsolvers backend (``daqp``, ``quadprog``, ``osqp``, ...).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from taskqp.constraints.base import INFINITY
from taskqp.errors import ConfigError
from taskqp.solver.problem import QPProblem, SolverResult


class SolverConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    backend: str = "proxsuite"
    regularization: float = Field(1e-6, ge=0)  # added to H's diagonal: keeps it positive definite
    eps_abs: float = Field(1e-9, gt=0)  # absolute tolerance where the backend takes one
    max_iterations: int = Field(1000, gt=0)


class Backend(ABC):
    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        self.config = config
        self.n, self.m = n, m

    @abstractmethod
    def solve(self, problem: QPProblem) -> SolverResult: ...


class ProxsuiteBackend(Backend):
    """Persistent dense proxQP with box constraints, warm-started from the previous solution."""

    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        super().__init__(config, n, m)
        import proxsuite

        self._proxsuite = proxsuite
        self._qp: Any = None
        self._warm = False

    def _create(self, problem: QPProblem) -> None:
        px = self._proxsuite
        qp = px.proxqp.dense.QP(self.n, 0, self.m, True)
        qp.settings.eps_abs = self.config.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.config.max_iterations
        qp.settings.verbose = False
        qp.init(
            problem.H,
            problem.g,
            None,
            None,
            problem.C,
            problem.row_lower,
            problem.row_upper,
            problem.lower,
            problem.upper,
        )
        self._qp = qp

    def solve(self, problem: QPProblem) -> SolverResult:
        px = self._proxsuite
        if self._qp is None:
            self._create(problem)
        else:
            self._qp.settings.initial_guess = px.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qp.update(
                problem.H,
                problem.g,
                None,
                None,
                problem.C,
                problem.row_lower,
                problem.row_upper,
                problem.lower,
                problem.upper,
            )
        self._qp.solve()
        info = self._qp.results.info
        status = info.status
        ok = status == px.proxqp.QPSolverOutput.PROXQP_SOLVED
        return SolverResult(self._qp.results.x.copy(), ok, str(status).rsplit(".", 1)[-1], int(info.iter))


class QpsolversBackend(Backend):
    """Any qpsolvers backend by name; two-sided rows become G x ≤ h."""

    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        super().__init__(config, n, m)
        import qpsolvers

        if config.backend not in qpsolvers.available_solvers:
            raise ConfigError(
                f"unknown QP backend {config.backend!r} (available: proxsuite, "
                f"{', '.join(sorted(qpsolvers.available_solvers))})",
                loc=("solver", "backend"),
            )
        self._solve_qp = qpsolvers.solve_qp

    def solve(self, problem: QPProblem) -> SolverResult:
        up = problem.row_upper < INFINITY
        lo = problem.row_lower > -INFINITY
        G = np.vstack([problem.C[up], -problem.C[lo]])
        h = np.concatenate([problem.row_upper[up], -problem.row_lower[lo]])
        has_rows = G.shape[0] > 0
        try:
            x = self._solve_qp(
                problem.H,
                problem.g,
                G if has_rows else None,
                h if has_rows else None,
                lb=problem.lower,
                ub=problem.upper,
                solver=self.config.backend,
            )
        except Exception as exc:  # backends raise their own types; report them uniformly
            return SolverResult(np.zeros(self.n), False, f"error: {exc}")
        if x is None or not np.all(np.isfinite(x)):
            return SolverResult(np.zeros(self.n), False, "infeasible")
        return SolverResult(np.asarray(x, dtype=float), True, "solved")


def make_backend(config: SolverConfig, n: int, m: int) -> Backend:
    if config.backend in ("proxsuite", "proxqp-persistent"):
        return ProxsuiteBackend(config, n, m)
    return QpsolversBackend(config, n, m)
