"""The QP assembly's compiled kernels against plain numpy references, on random problems."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp.constraints.base import INFINITY
from taskqp.solver.qp import (
    NON_FINITE,
    _box,
    _check,
    _clip,
    _cost,
    _first_empty,
    _log_scalars,
    _relax,
)


def test_relax_matches_numpy_on_the_used_rows_and_leaves_the_others() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        n, m = rng.integers(1, 12), rng.integers(1, 10)
        C = rng.normal(size=(m, n))
        lower = -rng.uniform(0.1, 5.0, n)
        upper = rng.uniform(0.1, 5.0, n)
        row_lower = rng.normal(0.0, 20.0, m)
        row_upper = row_lower + rng.uniform(-30.0, 30.0, m)
        used = np.sort(rng.choice(m, rng.integers(0, m + 1), replace=False)).astype(np.int64)
        at_u, at_l = C * upper, C * lower
        hi, lo = np.maximum(at_u, at_l).sum(axis=1), np.minimum(at_u, at_l).sum(axis=1)
        want_lower, want_upper = row_lower.copy(), row_upper.copy()
        want_lower[used] = np.minimum(row_lower[used], hi[used])
        want_upper[used] = np.maximum(row_upper[used], lo[used])
        count = int(
            np.count_nonzero(row_lower[used] > hi[used]) + np.count_nonzero(row_upper[used] < lo[used])
        )
        got_lower, got_upper = row_lower.copy(), row_upper.copy()
        marked = np.ones(m, dtype=bool)  # stale marks from an earlier build are cleared
        assert _relax(C, lower, upper, got_lower, got_upper, used, marked) == count
        want_marked = np.zeros(m, dtype=bool)
        want_marked[used] = (row_lower[used] > hi[used]) | (row_upper[used] < lo[used])
        np.testing.assert_array_equal(marked, want_marked)
        np.testing.assert_allclose(got_lower, want_lower, rtol=1e-12)
        np.testing.assert_allclose(got_upper, want_upper, rtol=1e-12)


def test_log_scalars_match_numpy() -> None:
    """Each task's ‖e‖, then per constraint its active bounds (only the sides it gives) and rows."""
    rng = np.random.default_rng(1)
    tol = 1e-6
    for _ in range(200):
        n, m, k = rng.integers(1, 12), rng.integers(1, 10), rng.integers(1, 4)
        x = rng.normal(size=n)
        C = rng.normal(size=(m, n))
        cx = C @ x
        # Some rows and bounds exactly at x, some within tol, the rest slack.
        pick = rng.integers(0, 3, m)
        row_lower = np.where(pick == 0, cx, cx - 1.0)
        row_upper = np.where(pick == 1, cx + 0.5 * tol, cx + 1.0)
        bounds = np.stack(
            [
                np.stack(
                    [np.where(rng.random(n) < 0.3, x, x - 1.0), np.where(rng.random(n) < 0.3, x, x + 1.0)]
                )
                for _ in range(k)
            ]
        )
        bounded = rng.random((k, 2)) < 0.7
        cuts = np.sort(rng.integers(0, m + 1, k + 1))
        row_start = cuts[:-1].astype(np.int64)
        used = np.array([rng.integers(0, cuts[j + 1] - cuts[j] + 1) for j in range(k)], dtype=np.int64)
        dims = rng.integers(1, 7, rng.integers(1, 4))
        errors = rng.normal(size=dims.sum())
        ends = np.cumsum(dims)
        slices = np.stack([ends - dims, ends], axis=1)[::-1].copy()  # not in stack order
        out = np.full(len(dims) + k, np.nan)
        _log_scalars(x, errors, slices, bounds, bounded, C, row_lower, row_upper, row_start, used, tol, out)
        for t, (a, b) in enumerate(slices):
            assert out[t] == pytest.approx(np.linalg.norm(errors[a:b]), rel=1e-15)
        for j in range(k):
            rows = slice(row_start[j], row_start[j] + used[j])
            want = np.count_nonzero((cx[rows] - row_lower[rows] <= tol) | (row_upper[rows] - cx[rows] <= tol))
            if bounded[j, 0]:
                want += np.count_nonzero(x - bounds[j, 0] <= tol)
            if bounded[j, 1]:
                want += np.count_nonzero(bounds[j, 1] - x <= tol)
            assert out[len(dims) + j] == want


def test_box_intersects_the_given_bounds_and_keeps_nan() -> None:
    rng = np.random.default_rng(6)
    for _ in range(200):
        n, k = rng.integers(1, 9), rng.integers(0, 4)
        bounds = rng.normal(size=(k, 2, n))
        bounds[:, 1] += 3.0
        bounded = rng.random((k, 2)) < 0.6
        if k and rng.random() < 0.3:
            bounds[rng.integers(0, k), rng.integers(0, 2), rng.integers(0, n)] = np.nan
        lower, upper = np.zeros(n), np.zeros(n)
        _box(bounds, bounded, lower, upper)
        want_lower, want_upper = np.full(n, -INFINITY), np.full(n, INFINITY)
        if bounded[:, 0].any():
            want_lower = np.maximum.reduce(bounds[bounded[:, 0], 0])
        if bounded[:, 1].any():
            want_upper = np.minimum.reduce(bounds[bounded[:, 1], 1])
        np.testing.assert_array_equal(lower, want_lower)
        np.testing.assert_array_equal(upper, want_upper)


def test_clip_and_first_empty_match_numpy() -> None:
    rng = np.random.default_rng(2)
    for _ in range(200):
        n = rng.integers(1, 12)
        lower, upper = rng.normal(size=n), rng.normal(size=n)
        empty = np.flatnonzero(lower > upper)
        assert _first_empty(lower, upper) == (empty[0] if empty.size else -1)
        upper = np.maximum(lower, upper)
        x = rng.normal(0.0, 2.0, n)
        want = np.clip(x, lower, upper)
        _clip(x, lower, upper)
        np.testing.assert_array_equal(x, want)


def test_cost_matches_numpy_with_a_kept_block() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        n, rows = rng.integers(1, 12), rng.integers(0, 15)
        first = rng.integers(0, rows + 1)
        A, b = rng.normal(size=(rows, n)), rng.normal(size=rows)
        kept = rng.normal(size=(n, n))
        kept = kept + kept.T
        H, g = np.full((n, n), np.nan), np.full(n, np.nan)  # every entry must be written
        _cost(A, b, first, kept, H, g)
        np.testing.assert_allclose(H, A[first:].T @ A[first:] + kept, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(H, H.T)
        np.testing.assert_allclose(g, -(b @ A), rtol=1e-12, atol=1e-12)


def test_check_finds_non_finite_data_and_empty_bounds() -> None:
    rng = np.random.default_rng(4)
    n, m = 5, 3
    for _ in range(200):
        H, g, C = rng.normal(size=(n, n)), rng.normal(size=n), rng.normal(size=(m, n))
        lower, upper = rng.normal(size=n) - 1.0, rng.normal(size=n) + 1.0
        row_lower, row_upper = np.full(m, -np.inf), np.full(m, np.inf)  # infinite bounds are allowed
        data = (H, g, C, lower, upper, row_lower, row_upper)
        kind = rng.integers(0, 4)
        if kind == 1:  # inf in H, g or C; or NaN in any array
            where = data[rng.integers(0, 3)]
            where.flat[rng.integers(0, where.size)] = rng.choice([np.inf, -np.inf, np.nan])
        elif kind == 2:
            where = data[rng.integers(3, 7)]
            where[rng.integers(0, where.size)] = np.nan
        elif kind == 3:
            lower[rng.integers(0, n)] = 5.0  # above every upper
        finite = all(np.isfinite(a).all() for a in data[:3]) and not any(np.isnan(a).any() for a in data[3:])
        empty = np.flatnonzero(lower > upper)
        want = NON_FINITE if not finite else (empty[0] if empty.size else -1)
        assert _check(*data) == want


def test_integration_matches_numpy() -> None:
    from taskqp.controller import _integrate

    rng = np.random.default_rng(5)
    q, v, a = rng.normal(size=(3, 9))
    want_v = v + a * 0.012
    want_q = q + want_v * 0.012
    _integrate(q, v, a, 0.012)
    np.testing.assert_array_equal(v, want_v)
    np.testing.assert_array_equal(q, want_q)
