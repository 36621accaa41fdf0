"""The QP assembly's compiled kernels against plain numpy references, on random problems."""

from __future__ import annotations

import numpy as np

from taskqp.solver.qp import (
    NON_FINITE,
    _active_bounds,
    _active_rows,
    _check,
    _clip,
    _cost,
    _first_empty,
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


def test_active_counts_match_numpy() -> None:
    rng = np.random.default_rng(1)
    tol = 1e-6
    for _ in range(200):
        n, m = rng.integers(1, 12), rng.integers(1, 10)
        x = rng.normal(size=n)
        C = rng.normal(size=(m, n))
        cx = C @ x
        # Some rows and bounds exactly at x, some within tol, the rest slack.
        pick = rng.integers(0, 3, m)
        row_lower = np.where(pick == 0, cx, cx - 1.0)
        row_upper = np.where(pick == 1, cx + 0.5 * tol, cx + 1.0)
        lower = np.where(rng.random(n) < 0.3, x, x - 1.0)
        upper = np.where(rng.random(n) < 0.3, x, x + 1.0)
        start, stop = sorted(rng.integers(0, m + 1, 2))
        want_rows = np.count_nonzero(
            (cx[start:stop] - row_lower[start:stop] <= tol) | (row_upper[start:stop] - cx[start:stop] <= tol)
        )
        assert _active_rows(C, x, row_lower, row_upper, start, stop, tol) == want_rows
        want_bounds = np.count_nonzero(x - lower <= tol) + np.count_nonzero(upper - x <= tol)
        assert _active_bounds(x, lower, upper, tol) == want_bounds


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
