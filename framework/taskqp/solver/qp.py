"""Assemble the QP over q̈ from task rows and constraint rows, once per step, into fixed buffers."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numba
import numpy as np

from taskqp.constraints.base import INFINITY, Constraint, ConstraintRows
from taskqp.errors import SolverError
from taskqp.robot.state import RobotState
from taskqp.solver.backends import SolverConfig, make_backend
from taskqp.solver.problem import QPProblem, SolverResult
from taskqp.tasks.base import Task


class RelaxationWarning(UserWarning):
    """Rows were relaxed to what the box can reach: a constraint could not be met as written."""


@numba.njit("int64(f8[:, :], f8[:], f8[:], f8[:], f8[:], int64[:], boolean[:])", cache=True)
def _relax(
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    used: np.ndarray,
    relaxed_rows: np.ndarray,
) -> int:
    """Bring the bounds of the rows ``used`` within what the box [lower, upper] can reach; count them
    and mark them in ``relaxed_rows`` (bool, every row).

    Compiled, and over the used rows only: the rows left empty have infinite bounds and stay so."""
    relaxed = 0
    relaxed_rows[:] = False
    for r in used:
        reach_hi = 0.0
        reach_lo = 0.0
        for j in range(C.shape[1]):
            at_upper, at_lower = C[r, j] * upper[j], C[r, j] * lower[j]
            reach_hi += max(at_upper, at_lower)
            reach_lo += min(at_upper, at_lower)
        if row_lower[r] > reach_hi:
            row_lower[r] = reach_hi
            relaxed += 1
            relaxed_rows[r] = True
        if row_upper[r] < reach_lo:
            row_upper[r] = reach_lo
            relaxed += 1
            relaxed_rows[r] = True
    return relaxed


@numba.njit("void(f8[:, :], f8[:], int64, f8[:, :], f8[:, :], f8[:])", cache=True)
def _cost(A: np.ndarray, b: np.ndarray, first: int, H_kept: np.ndarray, H: np.ndarray, g: np.ndarray) -> None:
    """H = Σ_{r ≥ first} A_rᵀA_r + H_kept (symmetric: each pair of entries computed once) and
    g = −Aᵀb over all rows (compiled: four numpy calls otherwise, on transposed small arrays)."""
    n = A.shape[1]
    for i in range(n):
        for j in range(i, n):
            h = 0.0
            for r in range(first, A.shape[0]):
                h += A[r, i] * A[r, j]
            H[i, j] = h + H_kept[i, j]
            H[j, i] = h + H_kept[j, i]
        s = 0.0
        for r in range(A.shape[0]):
            s += b[r] * A[r, i]
        g[i] = -s


@numba.njit("void(f8[:, :, :], b1[:, :], f8[:], f8[:])", cache=True)
def _box(bounds: np.ndarray, bounded: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    """The box lower ≤ q̈ ≤ upper: the largest of the constraints' lower bounds ``bounds[j, 0]`` and the
    smallest of their upper ones ``bounds[j, 1]``, over the constraints j that give them
    (``bounded[j, side]``); ±INFINITY where none does. A NaN anywhere stays NaN, as with np.maximum."""
    for i in range(lower.shape[0]):
        for side, out in ((0, lower), (1, upper)):
            value = -INFINITY if side == 0 else INFINITY
            first = True
            for j in range(bounds.shape[0]):
                if not bounded[j, side]:
                    continue
                b = bounds[j, side, i]
                if first or b != b or (value == value and (b > value if side == 0 else b < value)):
                    value = b  # (once NaN, NaN)
                first = False
            out[i] = value


ACTIVE = 1e-6  # a bound or row within this of x (rad/s², the rows' units) counts as active in the log

LOG_TYPES = (
    "f8[:], int64[:, :], f8[:, :, :], b1[:, :], f8[:, :], f8[:], f8[:], int64[:], int64[:]"  # log_arrays
)


@numba.njit(f"void(f8[:], {LOG_TYPES}, f8, f8[:])", cache=True)
def _log_scalars(
    x: np.ndarray,
    errors: np.ndarray,
    error_slices: np.ndarray,
    bounds: np.ndarray,
    bounded: np.ndarray,
    C: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    row_start: np.ndarray,
    rows_used: np.ndarray,
    tol: float,
    out: np.ndarray,
) -> None:
    """What the log records of the tasks and constraints, into ``out``: each task's ‖e‖ (its entries of
    the stacked ``errors`` are ``error_slices[t, 0]`` to ``error_slices[t, 1]``), then per constraint
    how many of its bounds and of its ``rows_used`` rows (from ``row_start``) are within ``tol`` of a
    bound at x (compiled, one call: the log asks every step)."""
    for t in range(error_slices.shape[0]):
        s = 0.0
        for i in range(error_slices[t, 0], error_slices[t, 1]):
            s += errors[i] * errors[i]
        out[t] = math.sqrt(s)
    first = error_slices.shape[0]
    for j in range(bounds.shape[0]):
        n = 0
        for i in range(x.shape[0]):
            if bounded[j, 0] and x[i] - bounds[j, 0, i] <= tol:
                n += 1
            if bounded[j, 1] and bounds[j, 1, i] - x[i] <= tol:
                n += 1
        for r in range(row_start[j], row_start[j] + rows_used[j]):
            cx = 0.0
            for i in range(x.shape[0]):
                cx += C[r, i] * x[i]
            if cx - row_lower[r] <= tol or row_upper[r] - cx <= tol:
                n += 1
        out[first + j] = n


@numba.njit("int64(f8[:], f8[:])", cache=True)
def _first_empty(lower: np.ndarray, upper: np.ndarray) -> int:
    """Index of the first variable with lower > upper, −1 if none."""
    for j in range(lower.shape[0]):
        if lower[j] > upper[j]:
            return j
    return -1


NON_FINITE = -2  # _check: H, g or C has NaN or inf, or a bound has NaN


@numba.njit("int64(f8[:, :], f8[:], f8[:, :], f8[:], f8[:], f8[:], f8[:])", cache=True)
def _check(
    H: np.ndarray,
    g: np.ndarray,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
) -> int:
    """NON_FINITE, else the first variable with empty bounds (:func:`_first_empty`), −1 if none.

    Compiled, one pass: the same with numpy is ~10 calls a step. Bounds may be infinite, not NaN."""
    for a in (H, C):
        for i in range(a.shape[0]):
            for j in range(a.shape[1]):
                if not np.isfinite(a[i, j]):
                    return NON_FINITE
    for j in range(g.shape[0]):
        if not np.isfinite(g[j]):
            return NON_FINITE
    for b in (lower, upper, row_lower, row_upper):
        for j in range(b.shape[0]):
            if np.isnan(b[j]):
                return NON_FINITE
    return _first_empty(lower, upper)


@numba.njit(
    "int64(f8[:, :], f8[:], int64, f8[:, :], f8[:, :], f8[:], f8[:, :, :], b1[:, :], f8[:], f8[:], f8[:, :], "
    "f8[:], f8[:])",
    cache=True,
)
def _assemble(
    A: np.ndarray,
    b: np.ndarray,
    first: int,
    H_kept: np.ndarray,
    H: np.ndarray,
    g: np.ndarray,
    bounds: np.ndarray,
    bounded: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    C: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
) -> int:
    """:func:`_cost` and :func:`_box`, then :func:`_check` of the whole problem, in one call."""
    _cost(A, b, first, H_kept, H, g)
    _box(bounds, bounded, lower, upper)
    return _check(H, g, C, lower, upper, row_lower, row_upper)


@numba.njit("void(f8[:], f8[:], f8[:])", cache=True)
def _clip(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    """x := clip(x, lower, upper) in place (compiled: np.clip's dispatch costs more than the work)."""
    for j in range(x.shape[0]):
        x[j] = min(max(x[j], lower[j]), upper[j])


class TaskQP:
    """min Σ ‖A_i q̈ − b_i‖² + λ‖q̈‖² under every constraint's bounds and rows.

    A task with ``constant_rows = True`` (the posture task) promises that its A changes only when
    its ``rows_version`` does: its block of H = Σ A_iᵀA_i is kept, with λI, and recomputed only then.
    Its rows come first in the stacked A, so the per-step product runs over the other rows only.
    """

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
        self._errors = np.zeros(rows)  # every task's e, stacked like the rows (for the log's norms)
        self._constant = [t for t in self.tasks if getattr(t, "constant_rows", False)]
        start = 0
        where = {}
        for task in self._constant + [t for t in self.tasks if t not in self._constant]:
            task.A = self._A[start : start + task.dim]  # tasks write their rows straight into the stack
            task.b = self._b[start : start + task.dim]
            task.error = self._errors[start : start + task.dim]
            where[id(task)] = (start, start + task.dim)
            start += task.dim
        self._error_slices = np.array([where[id(t)] for t in self.tasks], dtype=np.int64).reshape(-1, 2)
        self._first_varying = sum(t.dim for t in self._constant)
        self._A_constant = self._A[: self._first_varying]
        self._H_constant = np.zeros((nv, nv))  # λI + Σ AᵀA of the constant tasks
        self._constant_versions: tuple[int, ...] | None = None
        self._row_slices = []
        start = 0
        for c in self.constraints:
            self._row_slices.append(slice(start, start + c.max_rows))
            start += c.max_rows
        self.problem = QPProblem.allocate(nv, start)
        k = len(self.constraints)
        self._row_start = np.array([r.start for r in self._row_slices], dtype=np.int64)
        self._used = np.zeros(k, dtype=np.int64)  # rows each constraint filled at the last build
        self._bounds = np.zeros((k, 2, nv))  # each constraint's lower and upper bounds on q̈ at the last build
        self._bounded = np.zeros((k, 2), dtype=bool)  # which of them it gave
        self._given = [(False, False)] * k  # the same, as Python values (cheaper to compare)
        self._row_index = np.arange(start)
        self._used_rows = np.zeros(start, dtype=np.int64)  # indices of the rows filled at this build
        self.backend = make_backend(config, nv, start)
        self._relaxed = np.zeros(start, dtype=bool)
        self.constraint_rows: list[ConstraintRows] = []
        self.last: SolverResult | None = None
        self._checked = NON_FINITE  # _check of the problem at the last build (none yet)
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
        versions = tuple([t.rows_version for t in self._constant])  # type: ignore[attr-defined]
        if versions != self._constant_versions:
            np.matmul(self._A_constant.T, self._A_constant, out=self._H_constant)
            self._H_constant.flat[:: self.nv + 1] += self.config.regularization
            self._constant_versions = versions
        self.constraint_rows = []
        used_rows, bounds, bounded = self._used_rows, self._bounds, self._bounded
        count = 0
        for j, (c, rows) in enumerate(zip(self.constraints, self._row_slices, strict=True)):
            r = c.update(state)
            self.constraint_rows.append(r)
            lower, upper = r.lower, r.upper
            if lower is not None:
                bounds[j, 0] = lower
            if upper is not None:
                bounds[j, 1] = upper
            given = (lower is not None, upper is not None)
            if given != self._given[j]:
                self._given[j] = given
                bounded[j] = given
            used, before = r.rows, self._used[j]
            if used > c.max_rows:
                raise SolverError(f"constraint {c.name!r} gave {used} rows, more than max_rows={c.max_rows}")
            if used:
                end = rows.start + used
                p.C[rows.start : end] = r.matrix
                p.row_lower[rows.start : end] = r.row_lower
                p.row_upper[rows.start : end] = r.row_upper
                used_rows[count : count + used] = self._row_index[rows.start : end]
                count += used
            if used < before:  # only the rows this constraint filled last time and not now are emptied
                p.C[rows.start + used : rows.start + before] = 0.0
                p.row_lower[rows.start + used : rows.start + before] = -INFINITY
                p.row_upper[rows.start + used : rows.start + before] = INFINITY
            if used != before:
                self._used[j] = used
        # H, g from the rows; the box from the constraints' bounds, intersected; then the data checked
        # (the relaxation below moves finite row bounds only), for solve_built.
        self._checked = _assemble(
            self._A,
            self._b,
            self._first_varying,
            self._H_constant,
            p.H,
            p.g,
            bounds,
            bounded,
            p.lower,
            p.upper,
            p.C,
            p.row_lower,
            p.row_upper,
        )
        # A row asking more than any q̈ in the box can give (a pair already inside its safety distance
        # with a Jacobian of 2 mm/rad, torque limits beyond the acceleration limits) would make the
        # whole QP infeasible; it asks for the most the box allows instead, and is counted.
        self.relaxed_rows = (
            _relax(p.C, p.lower, p.upper, p.row_lower, p.row_upper, used_rows[:count], self._relaxed)
            if count
            else 0
        )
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

    def solve(self, state: RobotState) -> np.ndarray:
        """q̈ (rad/s²) at ``state``; raises :class:`SolverError` carrying a copy of the problem on failure."""
        return self.solve_built(self.build(state))

    def solve_built(self, problem: QPProblem) -> np.ndarray:
        """Solve what :meth:`build` filled in."""
        p = problem
        # A backend given NaN or inf spends its whole iteration budget (seconds with proxsuite) and fails.
        # build() checked its own problem already.
        bad = (
            self._checked
            if p is self.problem
            else _check(p.H, p.g, p.C, p.lower, p.upper, p.row_lower, p.row_upper)
        )
        if bad == NON_FINITE:
            raise SolverError("non-finite QP data (a task or constraint produced NaN or inf)", p.copy())
        if bad >= 0:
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
        _clip(result.x, problem.lower, problem.upper)
        return result.x

    def log_arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays :func:`_log_scalars` reads after x (the same objects for this TaskQP's life): the
        stacked errors and each task's slice of them, each constraint's bounds, which it gave, the
        rows and their bounds, each constraint's first row and rows used at the last build."""
        p = self.problem
        return (
            self._errors,
            self._error_slices,
            self._bounds,
            self._bounded,
            p.C,
            p.row_lower,
            p.row_upper,
            self._row_start,
            self._used,
        )
