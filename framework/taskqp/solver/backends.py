"""QP backends. This is the only module that knows QP libraries.

* ``proxsuite`` (default): one persistent ``proxsuite.proxqp.dense.QP`` created at start, updated
  and warm-started every step (a kept object: ~30 µs for 7 variables, against ~130 µs when
  ``qpsolvers.solve_qp`` re-creates it every call).
* ``daqp``: DAQP's own dual active-set solver called directly (bounds as simple bounds, no
  conversion), warm-started from the previous active set; the fastest on small dense problems.
* any other name: that qpsolvers backend (``quadprog``, ``osqp``, ``qpsolvers:daqp``, ...).

``max_iterations`` caps the iterations :attr:`SolverResult.iterations` reports, for every backend
that takes a cap: proxsuite's own count includes its inner (Newton) iterations, so it runs at most
``max_iterations // (INNER + 1)`` outer iterations of at most INNER inner ones (its default of 1,500
inner per outer iteration let one failing solve take 150,000); the persistent one splits that budget
between a warm run and, if it fails, a cold retry. After a failed solve the next one starts cold: a
failed solver's iterate is no guess for the next problem.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Literal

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
    # Warm-started solves take 2–10 iterations here, cold ones up to ~20; an infeasible problem runs
    # to the cap, which must keep it well under the control period (see benchmarks/failed_solve.py).
    max_iterations: int = Field(240, ge=12)  # ≥ 2 (INNER + 1): one proxsuite outer iteration per run
    # A row the box cannot reach is brought within reach and counted (warning the first time);
    # "error" makes that a failed solve instead.
    relaxation: Literal["warn", "error"] = "warn"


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


INNER = 5  # proxsuite inner iterations per outer one: cold solves here converge with 5 (none with 1)


def proxsuite_settings(max_iterations: int) -> dict[str, int]:
    """proxsuite's ``max_iter`` and ``max_iter_in`` such that its total count stays ≤ max_iterations."""
    return {"max_iter": max_iterations // (INNER + 1), "max_iter_in": INNER}


class ProxsuiteBackend(Backend):
    """Persistent dense proxQP with box constraints, warm-started from the previous solution."""

    def __init__(self, config: SolverConfig, n: int, m: int) -> None:
        super().__init__(config, n, m)
        import proxsuite

        self._proxsuite = proxsuite
        self._solved = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        self._qp: Any = None  # None: the next solve starts cold
        self._results: Any = None  # self._qp.results, kept: each attribute access costs ~1 µs

    def _create(self, problem: QPProblem) -> Any:
        px = self._proxsuite
        qp = px.proxqp.dense.QP(self.n, 0, self.m, True)
        qp.settings.eps_abs = self.config.eps_abs
        qp.settings.eps_rel = 0.0
        for key, value in proxsuite_settings(self.config.max_iterations // 2).items():
            setattr(qp.settings, key, value)
        # The cost ½‖A q̈ − b‖² + λ‖q̈‖² is bounded below, yet proxsuite certifies "unbounded" when a
        # step d lowers it with ‖H d‖ ≤ eps_dual_inf ‖d‖. Along the tasks' null space (a redundant arm)
        # H curves by λ alone, so its default 1e-4 must be set below λ: at λ = 1e-6, 1e-4 and 1e-5
        # called 7 and 17 of 600 panda QPs unbounded, 1e-7 none.
        qp.settings.eps_dual_inf = 0.1 * self.config.regularization
        qp.settings.verbose = False
        qp.init(*proxsuite_data(problem))
        self._qp, self._results = qp, qp.results
        return qp

    @property
    def warm(self) -> bool:
        """Whether the next solve starts from the previous solution."""
        return self._qp is not None

    def _attempt(self, problem: QPProblem) -> tuple[bool, int]:
        """One capped run, warm if there is a previous solution; (solved, iterations)."""
        qp = self._qp
        if qp is None:
            qp = self._create(problem)
            qp.solve()  # cold: proxsuite's default initial guess
            # Every later solve of this object starts from the previous result (a setting it keeps).
            qp.settings.initial_guess = self._proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        else:
            qp.update(*proxsuite_data(problem))
            qp.solve()
        info = self._results.info
        return info.status == self._solved, int(info.iter)

    def solve(self, problem: QPProblem) -> SolverResult:
        """Warm, and once cold if that hits its cap (a pinned joint can make a warm start take 150
        iterations where a cold one takes 6); each run gets half of ``max_iterations``."""
        warm = self.warm
        ok, iterations = self._attempt(problem)
        if not ok and warm:
            self._qp = None
            ok, more = self._attempt(problem)
            iterations += more
        results = self._results
        status = "solved" if ok else results.info.status.name
        if not ok:
            self._qp = None  # the next step starts cold
        return SolverResult(results.x.copy(), ok, status, iterations)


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

    @property
    def warm(self) -> bool:
        """Whether the next solve starts from the previous active set."""
        return bool(self._sense.any())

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
        self._sense[:] = 0  # a failed solve leaves no active set: the next one starts cold
        if ok:  # the active set is the next step's starting guess: sense 1 = active upper, 3 = active lower
            lam = info["lam"]
            self._sense[lam > 0] = 1
            self._sense[lam < 0] = 3
        return SolverResult(
            np.asarray(x), ok, "solved" if ok else f"daqp exit flag {flag}", int(info["iterations"])
        )


def qpsolvers_caps(solver: str, max_iterations: int) -> dict[str, int]:
    """The iteration cap in the solver's own keyword; {} for the solvers that take none (quadprog:
    Goldfarb–Idnani's dual active set is exact and stops after finitely many active-set changes)."""
    if solver == "proxqp":  # its one-shot solve takes no inner cap: only the outer loop is capped
        return {"max_iter": max_iterations}
    if solver == "daqp":
        return {"iter_limit": max_iterations}
    return {}


class QpsolversBackend(Backend):
    """Any qpsolvers backend by name, re-created each call (so always cold); rows become G x ≤ h."""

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
        self._qpsolvers = qpsolvers
        self._caps = qpsolvers_caps(self.solver, config.max_iterations)

    def solve(self, problem: QPProblem) -> SolverResult:
        qps = self._qpsolvers
        up = problem.row_upper < INFINITY
        lo = problem.row_lower > -INFINITY
        G = np.vstack([problem.C[up], -problem.C[lo]])
        h = np.concatenate([problem.row_upper[up], -problem.row_lower[lo]])
        has_rows = G.shape[0] > 0
        qp = qps.Problem(
            problem.H,
            problem.g,
            G if has_rows else None,
            h if has_rows else None,
            lb=problem.lower,
            ub=problem.upper,
        )
        try:
            solution = qps.solve_problem(qp, solver=self.solver, **self._caps)
        except Exception as exc:  # backends raise their own types; report them uniformly
            return SolverResult(np.zeros(self.n), False, f"error: {exc}")
        iterations = _iterations(solution.extras)
        x = solution.x
        if not solution.found or x is None or not np.all(np.isfinite(x)):
            return SolverResult(np.zeros(self.n), False, "infeasible", iterations)
        return SolverResult(np.asarray(x, dtype=float), True, "solved", iterations)


def _iterations(extras: dict[str, Any]) -> int:
    """The iteration count a qpsolvers solution carries, where its solver reports one (else 0)."""
    if "info" in extras and hasattr(extras["info"], "iter"):  # proxqp
        return int(extras["info"].iter)
    if "iterations" in extras:  # quadprog: [iterations, constraints dropped]
        return int(np.ravel(extras["iterations"])[0])
    return 0


NATIVE: dict[str, type[Backend]] = {"proxsuite": ProxsuiteBackend, "daqp": DaqpBackend}


def make_backend(config: SolverConfig, n: int, m: int) -> Backend:
    """The backend named in ``config``: a native one, else that qpsolvers solver."""
    return NATIVE.get(config.backend, QpsolversBackend)(config, n, m)
