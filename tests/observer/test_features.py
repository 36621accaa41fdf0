"""The one feature path: known values of each history kind, and parity between the features computed
live during a real collection (the controller's values at each step) and feature_matrix on the stored
dataset."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from taskqp_plugins.observer.dataset import read_dataset
from taskqp_plugins.observer.features import (
    EMA_TAU,
    FLIP_CAP,
    HISTORY_KINDS,
    INSTANT_KINDS,
    FeatureBuilder,
    candidate_names,
    feature_matrix,
    measurement_offset,
)

DT = 0.012
ARM = ("A", "B")


def _push_all(builder: FeatureBuilder, rows: list[tuple[float, ...]]) -> np.ndarray:
    """rows of (q_d, qdot_d, qddot_d, tau_d, q) for joint A; joint B mirrors with the opposite sign."""
    out = []
    for q_d, qdot_d, qddot_d, tau_d, q in rows:
        v = [np.array([x, -x]) for x in (q_d, qdot_d, qddot_d, tau_d, q)]
        out.append(builder.push(*v))
    return np.array(out)


def test_names_order_and_instant_kinds() -> None:
    names = ["B.tau_d", "A.qdot_d", "A.qddot_d"]
    builder = FeatureBuilder(names, ARM, DT)
    row = builder.push(np.zeros(2), np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0]))
    assert row.tolist() == [6.0, 1.0, 3.0]


def test_history_kinds_on_a_known_sequence() -> None:
    names = [f"A.{k}" for k in HISTORY_KINDS]
    builder = FeatureBuilder(names, ARM, DT, measurement_offset=2)
    # τ_d: +1 for 5 cycles, then −1; q̇_d: +1 for 3 cycles then −1 (q_d rising 0.1/cycle then falling).
    q_d = [0.1 * i if i < 3 else 0.2 - 0.1 * (i - 3) for i in range(12)]
    rows = [
        (q_d[i], 1.0 if i < 3 else -1.0, 0.0, 1.0 if i < 5 else -1.0, q_d[i] - 0.01 * i) for i in range(12)
    ]
    out = _push_all(builder, rows)
    col = {k: out[:, i] for i, k in enumerate(HISTORY_KINDS)}
    tau = np.array([r[3] for r in rows])
    qdot = np.array([r[1] for r in rows])
    for lag in (2, 4, 8):  # before the start, the first value
        expected = np.array([tau[max(i - lag, 0)] for i in range(12)])
        np.testing.assert_array_equal(col[f"tau_d_lag{lag}"], expected)
        np.testing.assert_array_equal(col[f"qdot_d_lag{lag}"], [qdot[max(i - lag, 0)] for i in range(12)])
    window = round(0.1 / DT)  # 8 cycles
    expected_mean = [np.sign(tau[max(0, i - window + 1) : i + 1]).mean() for i in range(12)]
    np.testing.assert_allclose(col["tau_sign_mean"], expected_mean, atol=1e-15)
    # no flip seen before cycle 5: capped; then 0, dt, 2 dt, ...
    np.testing.assert_allclose(col["t_since_tau_flip"][:5], FLIP_CAP)
    np.testing.assert_allclose(col["t_since_tau_flip"][5:], DT * np.arange(7), atol=1e-12)
    # impulse of τ_d since its flip: Σ τ_d dt from the first cycle, then from the flip at cycle 5
    np.testing.assert_allclose(col["tau_impulse"][:5], DT * np.arange(1, 6), atol=1e-15)
    np.testing.assert_allclose(col["tau_impulse"][5:], -DT * np.arange(1, 8), atol=1e-15)
    # travel since the velocity reversal at cycle 3 (q_d there: 0.2): unsigned and signed
    np.testing.assert_allclose(col["travel_since_reversal"][:3], q_d[:3], atol=1e-12)
    np.testing.assert_allclose(col["travel_since_reversal"][3:], np.abs(np.array(q_d[3:]) - 0.2), atol=1e-12)
    np.testing.assert_allclose(col["move_since_reversal"][:3], q_d[:3], atol=1e-12)
    np.testing.assert_allclose(col["move_since_reversal"][3:], np.array(q_d[3:]) - 0.2, atol=1e-12)
    assert np.all(col["move_since_reversal"][4:] < 0)  # moving down since the reversal
    # τ_d low-passed with time constant EMA_TAU, starting at the first value
    alpha = 1 - np.exp(-DT / EMA_TAU)
    ema, expected_ema = 1.0, []
    for x in tau:
        ema += alpha * (x - ema)
        expected_ema.append(ema)
    np.testing.assert_allclose(col["tau_d_ema"], expected_ema, atol=1e-15)
    # eps_lag: q_d two cycles back minus this cycle's reading; 0 until then
    q_meas = [r[4] for r in rows]
    np.testing.assert_array_equal(col["eps_lag"][:2], 0.0)
    np.testing.assert_allclose(col["eps_lag"][2:], [q_d[i - 2] - q_meas[i] for i in range(2, 12)], atol=1e-15)


def test_reset_forgets_history() -> None:
    builder = FeatureBuilder(["A.tau_d_lag2"], ARM, DT)
    for tau in (1.0, 2.0, 3.0):
        builder.push(np.zeros(2), np.zeros(2), np.zeros(2), np.full(2, tau))
    builder.reset()
    assert builder.push(np.zeros(2), np.zeros(2), np.zeros(2), np.full(2, 7.0))[0] == 7.0


def test_bad_names_and_missing_offset() -> None:
    with pytest.raises(ValueError, match="not an arm joint"):
        FeatureBuilder(["C.tau_d"], ARM, DT)
    with pytest.raises(ValueError, match="unknown kind"):
        FeatureBuilder(["A.torque"], ARM, DT)
    with pytest.raises(ValueError, match="measurement_offset"):
        FeatureBuilder(["A.eps_lag"], ARM, DT)


def test_feature_matrix_resets_at_each_episode() -> None:
    names = candidate_names(ARM, ("tau_d_lag2", "eps_lag"))
    n = 6
    frame = {"episode": np.array([0, 0, 0, 1, 1, 1])}
    for kind in ("q_d", "qdot_d", "qddot_d", "tau_d", "q"):
        for j in ARM:
            frame[f"{kind}.{j}"] = np.arange(n, dtype=float) + (10 if kind == "q" else 0)
    out = feature_matrix(frame, names, ARM, DT, measurement_offset=1)
    lag = out[:, names.index("A.tau_d_lag2")]
    assert lag.tolist() == [0.0, 0.0, 0.0, 3.0, 3.0, 3.0]
    eps = out[:, names.index("A.eps_lag")]  # q_d[k−1] − q[k−1 row] within the episode
    assert eps.tolist() == [0.0, -10.0, -10.0, 0.0, -10.0, -10.0]


@pytest.fixture(scope="module")
def live_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("live") / "data"
    command = [sys.executable, "-m", "taskqp.cli", "observer", "collect", "--out", str(out)]
    command += ["--duration", "6", "--shard-seconds", "2", "--with-features", "--no-progress"]
    subprocess.run(command, check=True, timeout=300)
    return out


def test_live_features_equal_feature_matrix_on_the_stored_data(live_dataset: Path) -> None:
    table, manifest = read_dataset(live_dataset)
    names = [c.removeprefix("feature.") for c in table.column_names if c.startswith("feature.")]
    kinds = {n.rpartition(".")[2] for n in names}
    lags = {f"{base}_lag{n}" for base in ("tau_d", "qdot_d") for n in (2, 4, 8)}
    assert set(HISTORY_KINDS) - lags <= kinds  # every other history kind, and one lag
    assert set(INSTANT_KINDS) <= kinds
    episode = np.asarray(table["episode"])
    first = episode == episode[0]  # the live builder cannot know of a later drop: the first episode
    assert first.sum() > 300
    offset = manifest["measurement_offset"]
    assert offset == measurement_offset(manifest["latency_cycles"])
    arm = manifest["arm_joints"]
    stored = feature_matrix(table, names, arm, manifest["dt"], measurement_offset=offset)
    live = np.column_stack([np.asarray(table[f"feature.{n}"]) for n in names])
    np.testing.assert_array_equal(stored[first], live[first])
    # ε is what the controller sent minus the reading that answers it, stored as such
    for j in arm:
        eps = np.asarray(table[f"q_d.{j}"]) - np.asarray(table[f"q.{j}"])
        np.testing.assert_array_equal(np.asarray(table[f"eps.{j}"]), eps)


def test_each_kind_alone_equals_its_column_among_all() -> None:
    """A builder asked for one kind computes it as the builder asked for every kind does."""
    rng = np.random.default_rng(1)
    rows = [tuple(rng.normal(size=5)) for _ in range(40)]
    every = [f"A.{k}" for k in (*INSTANT_KINDS, *HISTORY_KINDS)]
    full = _push_all(FeatureBuilder(every, ARM, DT, measurement_offset=2), rows)
    for i, name in enumerate(every):
        alone = _push_all(FeatureBuilder([name], ARM, DT, measurement_offset=2), rows)
        np.testing.assert_array_equal(alone[:, 0], full[:, i], err_msg=name)


def test_push_cycle_by_cycle_equals_feature_matrix_over_episodes() -> None:
    """The runtime's one push per cycle and the dataset's whole-table call give the same bits."""
    rng = np.random.default_rng(3)
    n = 300
    episode = np.repeat([0, 1, 2], [120, 30, 150])
    frame: dict[str, np.ndarray] = {"episode": episode}
    for kind in ("q_d", "qdot_d", "qddot_d", "tau_d", "q"):
        for j in ARM:
            frame[f"{kind}.{j}"] = np.cumsum(rng.normal(size=n)) * 0.01  # signs flip now and then
    names = candidate_names(ARM, (*INSTANT_KINDS, *HISTORY_KINDS))
    table = feature_matrix(frame, names, ARM, DT, measurement_offset=2)
    builder = FeatureBuilder(names, ARM, DT, measurement_offset=2)
    rows = []
    for r in range(n):
        if r == 0 or episode[r] != episode[r - 1]:
            builder.reset()
        v = [np.array([frame[f"{k}.{j}"][r] for j in ARM]) for k in ("q_d", "qdot_d", "qddot_d", "tau_d")]
        first = int(np.flatnonzero(episode == episode[r])[0])
        measured = (
            np.array([frame[f"q.{j}"][r - 2] for j in ARM]) if r - 2 >= first else v[0]
        )  # the encoders of cycle r: the reading stored with row r − offset
        rows.append(builder.push(*v, measured))
    np.testing.assert_array_equal(np.array(rows), table)
