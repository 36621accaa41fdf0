"""Assemble the QP over q̈ from task rows and constraint rows, once per step, into fixed buffers."""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from taskqp.constraints.base import INFINITY, Constraint, ConstraintRows
from taskqp.errors import SolverError
from taskqp.robot.state import RobotState
from taskqp.solver.backends import SolverConfig, make_backend
from taskqp.solver.problem import QPProblem, SolverResult
from taskqp.tasks.base import Task


class RelaxationWarning(UserWarning):
    """Rows were relaxed to what the box can reach: a constraint could not be met as written."""


class TaskQP:
    """min Σ ‖A_i q̈ − b_i‖² + λ‖q̈‖² under every constraint's bounds and rows."""

    def __init__(
        self, tasks: Sequence[Task], constraints: Sequence[Constraint], nv: int, config: SolverConfig
    ) -> None:
        self.tasks = list(tasks)
        self.constraints = list(constraints)
        self.nv = nv
        self.config = config
        rows = sum(t.dim for t in self.tasks)
        self._A = np.zeros((rows, nv))
        self._b = np.zeros(rows)
        start = 0
        for task in self.tasks:  # tasks write their rows straight into the stacked arrays (views)
            task.A = self._A[start : start + task.dim]
            task.b = self._b[start : start + task.dim]
            start += task.dim
        self._row_slices = []
        start = 0
        for c in self.constraints:
            self._row_slices.append(slice(start, start + c.max_rows))
            start += c.max_rows
        self.problem = QPProblem.allocate(nv, start)
        self._reg = config.regularization * np.eye(nv)
        self.backend = make_backend(config, nv, start)
        self._relaxed = np.zeros(start, dtype=bool)
        self.constraint_rows: list[ConstraintRows] = []
        self.last: SolverResult | None = None
        # Counters for warnings and summaries (none is computed for the log on the hot path).
        self.relaxed_rows = 0  # rows brought within the box's reach at the last build
        self.relaxed_total = 0  # summed over builds since start
        self.failures = 0  # failed solves since start
        self.worst_iterations = 0  # most iterations one solve took since start

    def build(self, state: RobotState) -> QPProblem:
        """Update every task and constraint at ``state`` and fill the problem buffers."""
        for task in self.tasks:
            task.update(state)
        p = self.problem
        np.matmul(self._A.T, self._A, out=p.H)
        p.H += self._reg
        np.matmul(self._b, self._A, out=p.g)
        np.negative(p.g, out=p.g)
        p.lower[:] = -INFINITY
        p.upper[:] = INFINITY
        self.constraint_rows = []
        for c, rows in zip(self.constraints, self._row_slices, strict=True):
            r = c.update(state)
            self.constraint_rows.append(r)
            if r.lower is not None:
                np.maximum(p.lower, r.lower, out=p.lower)
            if r.upper is not None:
                np.minimum(p.upper, r.upper, out=p.upper)
            used = r.rows
            block = p.C[rows]
            if used:
                if used > c.max_rows:
                    raise SolverError(
                        f"constraint {c.name!r} gave {used} rows, more than max_rows={c.max_rows}"
                    )
                block[:used] = r.matrix
                p.row_lower[rows.start : rows.start + used] = r.row_lower
                p.row_upper[rows.start : rows.start + used] = r.row_upper
            if used < c.max_rows:
                block[used:] = 0.0
                p.row_lower[rows.start + used : rows.stop] = -INFINITY
                p.row_upper[rows.start + used : rows.stop] = INFINITY
        self._relax_rows(p)
        if self.relaxed_rows:
            self._report_relaxation()
        return p

    def reset(self) -> None:
        """Zero the counters (a controller's start)."""
        self.relaxed_rows = self.relaxed_total = self.failures = self.worst_iterations = 0

    def _report_relaxation(self) -> None:
        first = self.relaxed_total == 0
        self.relaxed_total += self.relaxed_rows
        owners = [
            c.name
            for c, rows in zip(self.constraints, self._row_slices, strict=True)
            if self._relaxed[rows].any()
        ]
        message = (
            f"{self.relaxed_rows} row(s) of {', '.join(owners)} asked more than the acceleration box allows "
            "and were relaxed to its reach"
        )
        if self.config.relaxation == "error":
            raise SolverError(f"{message} (solver.relaxation: error)", self.problem.copy())
        if first:
            warnings.warn(
                f"{message}; counted in solver.relaxed_rows from now on", RelaxationWarning, stacklevel=3
            )

    def _relax_rows(self, p: QPProblem) -> None:
        """Bring each row's bounds within what the box can reach.

        A row asking more than any q̈ in the box can give (a pair already inside its safety distance
        with a Jacobian of 2 mm/rad, torque limits beyond the acceleration limits) would make the
        whole QP infeasible; it asks for the most the box allows instead, and is counted."""
        if not p.m:
            self.relaxed_rows = 0
            return
        at_upper, at_lower = p.C * p.upper, p.C * p.lower
        reach_hi = np.maximum(at_upper, at_lower).sum(axis=1)
        reach_lo = np.minimum(at_upper, at_lower).sum(axis=1)
        too_high, too_low = p.row_lower > reach_hi, p.row_upper < reach_lo
        self._relaxed = too_high | too_low
        self.relaxed_rows = int(np.count_nonzero(too_high) + np.count_nonzero(too_low))
        if self.relaxed_rows:
            np.minimum(p.row_lower, reach_hi, out=p.row_lower)
            np.maximum(p.row_upper, reach_lo, out=p.row_upper)

    def solve(self, state: RobotState) -> np.ndarray:
        """q̈ (rad/s²) at ``state``; raises :class:`SolverError` carrying a copy of the problem on failure."""
        return self.solve_built(self.build(state))

    def solve_built(self, problem: QPProblem) -> np.ndarray:
        """Solve what :meth:`build` filled in."""
        if np.any(problem.lower > problem.upper):
            bad = int(np.argmax(problem.lower - problem.upper))
            raise SolverError(
                f"empty bounds on joint {bad}: {problem.lower[bad]:.6g} > {problem.upper[bad]:.6g}",
                problem.copy(),
            )
        result = self.backend.solve(problem)
        self.last = result
        self.worst_iterations = max(self.worst_iterations, result.iterations)
        if not result.ok:
            self.failures += 1
            raise SolverError(f"QP backend {self.config.backend!r} failed: {result.status}", problem.copy())
        # Box bounds are hard: remove the solver's tolerance-level excursions past them.
        np.clip(result.x, problem.lower, problem.upper, out=result.x)
        return result.x

    def active_rows(self, x: np.ndarray, tol: float = 1e-6) -> list[int]:
        """Per constraint, how many of its bounds and rows are active at x."""
        p = self.problem
        counts = []
        for r, rows in zip(self.constraint_rows, self._row_slices, strict=True):
            n = 0
            if r.lower is not None:
                n += int(np.count_nonzero(x - r.lower <= tol))
            if r.upper is not None:
                n += int(np.count_nonzero(r.upper - x <= tol))
            if r.rows:
                cx = p.C[rows.start : rows.start + r.rows] @ x
                n += int(np.count_nonzero((cx - r.row_lower <= tol) | (r.row_upper - cx <= tol)))
            counts.append(n)
        return counts
