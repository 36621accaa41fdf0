"""QP backends. This is the only module that knows QP libraries.

* ``proxsuite`` (default): one persistent ``proxsuite.proxqp.dense.QP`` created at start, updated
  and warm-started every step (a kept object: ~30 µs for 7 variables, against ~130 µs when
  ``qpsolvers.solve_qp`` re-creates it every call).
* ``daqp``: DAQP's own dual active-set solver called directly (bounds as simple bounds, no
  conversion), warm-started from the previous active set; the fastest on small dense problems.
* any other name: that qpsolvers backend (``quadprog``, ``osqp``, ``qpsolvers:daqp``, ...).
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
    eps_abs: float = Field(1e-8, gt=0)  # absolute tolerance (proxsuite's eps_abs, daqp's primal_tol)
    # Warm-started solves take 2–10 iterations here; an infeasible problem runs to the limit, ~7 ms
    # at 100 for pepper's 15 joints, which must stay under the control period.
    max_iterations: int = Field(100, gt=0)


class Backend(ABC):
    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        self.config = config
        self.n, self.m = n, m

    @abstractmethod
    def solve(self, problem: QPProblem) -> SolverResult: ...


def proxsuite_data(problem: QPProblem) -> tuple[Any, ...]:
    """Arguments of proxsuite's dense ``init``/``update``: H, g, no equalities, rows, then the box."""
    return (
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


class ProxsuiteBackend(Backend):
    """Persistent dense proxQP with box constraints, warm-started from the previous solution."""

    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        super().__init__(config, n, m)
        import proxsuite

        self._proxsuite = proxsuite
        self._solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        self._qp: Any = None
        self._warm = False

    def _create(self, problem: QPProblem) -> None:
        px = self._proxsuite
        qp = px.proxqp.dense.QP(self.n, 0, self.m, True)
        qp.settings.eps_abs = self.config.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.config.max_iterations
        # The cost ½‖A q̈ − b‖² + λ‖q̈‖² is bounded below, yet proxsuite certifies "unbounded" when a
        # step d lowers it with ‖H d‖ ≤ eps_dual_inf ‖d‖. Along the tasks' null space (a redundant arm)
        # H curves by λ alone, so its default 1e-4 must be set below λ: at λ = 1e-6, 1e-4 and 1e-5
        # called 7 and 17 of 600 panda QPs unbounded, 1e-7 none.
        qp.settings.eps_dual_inf = 0.1 * self.config.regularization
        qp.settings.verbose = False
        qp.init(*proxsuite_data(problem))
        self._qp = qp

    def solve(self, problem: QPProblem) -> SolverResult:
        px = self._proxsuite
        if self._qp is None:
            self._create(problem)
        else:
            self._qp.settings.initial_guess = px.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qp.update(*proxsuite_data(problem))
        self._qp.solve()
        info = self._qp.results.info
        ok = info.status == self._solved
        return SolverResult(
            self._qp.results.x.copy(), ok, "solved" if ok else info.status.name, int(info.iter)
        )


class DaqpBackend(Backend):
    """DAQP called directly: simple bounds first, then the rows; warm-started from the last active set."""

    _SOLVED = (1, 2)  # optimal; optimal with soft constraints violated (none here)

    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        super().__init__(config, n, m)
        import daqp

        self._solve = daqp.solve
        self._upper = np.zeros(n + m)
        self._lower = np.zeros(n + m)
        self._sense = np.zeros(n + m, dtype=np.int32)

    def solve(self, problem: QPProblem) -> SolverResult:
        n = self.n
        self._upper[:n], self._upper[n:] = problem.upper, problem.row_upper
        self._lower[:n], self._lower[n:] = problem.lower, problem.row_lower
        x, _, flag, info = self._solve(
            problem.H,
            problem.g,
            problem.C,
            self._upper,
            self._lower,
            self._sense,
            primal_tol=self.config.eps_abs,
            iter_limit=self.config.max_iterations,
        )
        ok = flag in self._SOLVED
        self._sense[:] = 0
        if ok:  # the active set is the next step's starting guess: sense 1 = active upper, 3 = active lower
            lam = info["lam"]
            self._sense[lam > 0] = 1
            self._sense[lam < 0] = 3
        return SolverResult(
            np.asarray(x), ok, "solved" if ok else f"daqp exit flag {flag}", int(info["iterations"])
        )


class QpsolversBackend(Backend):
    """Any qpsolvers backend by name; two-sided rows become G x ≤ h."""

    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        super().__init__(config, n, m)
        import qpsolvers

        self.solver = config.backend.removeprefix("qpsolvers:")
        if self.solver not in qpsolvers.available_solvers:
            raise ConfigError(
                f"unknown QP backend {config.backend!r} (available: {', '.join(NATIVE)}, and through "
                f"qpsolvers: {', '.join(sorted(qpsolvers.available_solvers))})",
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
                solver=self.solver,
            )
        except Exception as exc:  # backends raise their own types; report them uniformly
            return SolverResult(np.zeros(self.n), False, f"error: {exc}")
        if x is None or not np.all(np.isfinite(x)):
            return SolverResult(np.zeros(self.n), False, "infeasible")
        return SolverResult(np.asarray(x, dtype=float), True, "solved")


NATIVE: dict[str, type[Backend]] = {"proxsuite": ProxsuiteBackend, "daqp": DaqpBackend}


def make_backend(config: SolverConfig, n: int, m: int) -> Backend:
    """The backend named in ``config``: a native one, else that qpsolvers solver."""
    return NATIVE.get(config.backend, QpsolversBackend)(config, n, m)
