"""The soak's schedule analysis (taskqp.bench.schedule): lateness against the ticks, skipped ones
included, and a drift read that load does not tilt but a drifting schedule does."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp.bench.schedule import lateness_s, phase_drift_us_per_min

DT = 0.012  # s, the realtime robot's cycle


def test_lateness_counts_skipped_ticks() -> None:
    """States 0, 1, 2 with two ticks skipped before the third: sent at ticks 0, 1 and 4, all on time."""
    seq = np.array([0.0, 1.0, 2.0])
    missed = np.array([0.0, 0.0, 2.0])
    t0 = 5e12  # ns, any monotonic origin
    send = t0 + np.array([0, 1, 4]) * DT * 1e9 + np.array([0.0, 300e3, 0.0])  # the second 300 µs late
    np.testing.assert_allclose(lateness_s(seq, missed, send, DT), [0.0, 300e-6, 0.0], atol=1e-9)


def _five_minutes(drift_us_per_min: float, loaded_tail: float, seed: int = 0) -> tuple[np.ndarray, ...]:
    """A 5-minute realtime run's (minutes, lateness s): a 0–80 µs floor, a fifth of the states delayed by
    load (exponential, 1 ms mean) and, over the last ``loaded_tail`` of the run, every state 400 µs later
    and half of them delayed (the soak beside the suite's heaviest tests)."""
    rng = np.random.default_rng(seed)
    n = round(300 / DT)
    minutes = np.arange(n) * DT / 60
    late = rng.uniform(0, 80e-6, n) + (rng.random(n) < 0.2) * rng.exponential(1e-3, n)
    tail = minutes > 5 * (1 - loaded_tail)
    late[tail] += 400e-6 + (rng.random(tail.sum()) < 0.5) * rng.exponential(2e-3, tail.sum())
    return minutes, late + drift_us_per_min * 1e-6 * minutes


@pytest.mark.parametrize("loaded_tail", [0.0, 0.3])
def test_load_at_one_end_of_the_run_is_not_read_as_drift(loaded_tail: float) -> None:
    minutes, late = _five_minutes(0.0, loaded_tail)
    assert abs(phase_drift_us_per_min(minutes, late)) < 30


@pytest.mark.parametrize("drift", [-150.0, 60.0, 150.0, 2000.0])
@pytest.mark.parametrize("loaded_tail", [0.0, 0.3])
def test_a_drifting_schedule_is_read_at_its_drift(drift: float, loaded_tail: float) -> None:
    minutes, late = _five_minutes(drift, loaded_tail, seed=1)
    assert phase_drift_us_per_min(minutes, late) == pytest.approx(drift, abs=30)
