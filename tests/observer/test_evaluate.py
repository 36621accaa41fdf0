"""Evaluation metrics on known data, and ``taskqp observer evaluate`` end to end on real small data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from taskqp_plugins.observer.baselines import Scores
from taskqp_plugins.observer.evaluate import ORDER, Push, chance_windows, detect, direction_counts, fp_stats
from tests.observer.pipeline import JOINTS, free_data, taskqp, touch_data, trained_models


def test_false_positive_rates_on_known_flags() -> None:
    flags = np.zeros((1000, 3), dtype=bool)
    flags[10:20, 0] = True  # one alarm of 10 samples on joint 0
    flags[15:25, 1] = True  # overlapping joint 1: still one any-joint alarm (10..24)
    flags[500, 2] = True  # a second alarm
    flags[600:602, 0] = True  # a third
    episode = np.zeros(1000, int)
    episode[600:] = 1
    flags[599, 0] = True  # ends episode 0; 600 starts episode 1: a new alarm there
    st = fp_stats(flags, episode, dt=0.012)
    assert st["per_joint"] == [13 / 1000, 10 / 1000, 1 / 1000]
    assert st["any"] == (15 + 1 + 1 + 2) / 1000
    minutes = 1000 * 0.012 / 60
    # rising edges at 10, 500, 599 and 600 (a new episode starts flagged): four alarms
    assert st["per_min_any"] == pytest.approx(4 / minutes)


def test_detection_latency_and_chance_windows_on_known_data() -> None:
    n = 400
    anyflag = np.zeros(n, dtype=bool)
    anyflag[105] = True  # push A (onset 100) seen 5 rows later
    anyflag[330] = True  # after push B's window: B is missed
    anyflag[30] = True  # a false alarm in push-free time: one chance window fires
    pushes = [Push(0, 100, 130, 10.0, "hand", "step", True), Push(1, 300, 330, 10.0, "hand", "step", False)]
    assert detect(anyflag, pushes, window=10) == [5, None]
    pid = np.full(n, -1)
    pid[100:130], pid[300:330] = 0, 1
    table = pa.table({"episode": np.zeros(n, int), "push_id": pid, "contact": pid >= 0})
    starts = chance_windows(table, pushes, window=25, dt=0.012)
    clear = round(0.3 / 0.012)  # 25 rows after each push stay out
    assert all(k + 25 <= 100 or 130 + clear <= k < 300 or k >= 330 + clear for k in starts)
    assert list(starts[:4]) == [0, 25, 50, 75]  # non-overlapping, from the start
    fired = [anyflag[k : k + 25].any() for k in starts]
    assert sum(fired) == 1


def test_direction_counts_use_the_sign_convention_of_each_method() -> None:
    tau_ext = np.array([[1.0], [1.0], [-1.0], [0.01], [1.0]])
    residual = np.array([[-0.1], [0.1], [0.1], [0.1], [-0.1]])  # position residual: push up → r < 0
    flags = np.array([[True], [True], [True], [True], [False]])
    push = [Push(0, 0, 5, 10.0, "hand", "step", True)]
    right, total = direction_counts(Scores("xgboost", residual, "rad", -1.0), flags, tau_ext, push)
    assert (right, total) == (2, 3)  # row 3's |τ_ext| is below the minimum, row 4 is not flagged
    right, total = direction_counts(Scores("momentum", -residual, "N·m", 1.0), flags, tau_ext, push)
    assert (right, total) == (2, 3)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    models = trained_models(tmp_path_factory)
    out = tmp_path_factory.mktemp("report") / "report"
    taskqp(
        *("observer", "evaluate", str(models), "--out", str(out)),
        *("--free", str(free_data(tmp_path_factory)), "--touch", str(touch_data(tmp_path_factory))),
        *("--momentum-rows", "4000"),
    )
    return out


def test_report_has_the_issue_schema_for_every_method(report: Path) -> None:
    rep = json.loads((report / "report.json").read_text())
    assert rep["delta_deg"] == pytest.approx(2.5)
    assert rep["samples"] > 0
    assert list(rep["methods"]) == list(ORDER)
    for name, m in rep["methods"].items():
        assert set(m["fp_rate"]) == {*JOINTS, "any"}, name
        assert all(0.0 <= v <= 1.0 for v in m["fp_rate"].values())
        assert m["fp_rate"]["any"] >= max(m["fp_rate"][j] for j in JOINTS)
        assert m["fp_per_min_any"] >= 0.0
        assert m["detection"], name
        for key, d in m["detection"].items():
            assert key.split("N_")[1].split("_ramp")[0] in {"hand", "forearm", "upper_arm", "any"}
            assert 0.0 <= d["rate"] <= 1.0 and 0.0 <= d["chance"] <= 1.0 and d["n"] > 0
        assert m["direction_accuracy"] is None or 0.0 <= m["direction_accuracy"] <= 1.0
    raw, paper = rep["methods"]["raw"], rep["methods"]["xgboost"]
    # the learned model explains the free-motion error the raw threshold mistakes for contact
    assert paper["fp_rate"]["any"] < raw["fp_rate"]["any"]
    # the spread threshold is never below δ: the same residuals flag at most as often as at δ alone
    spread, fixed = rep["methods"]["xgboost+history"], rep["methods"]["xgboost+history fixed δ"]
    assert all(spread["fp_rate"][k] <= fixed["fp_rate"][k] for k in (*JOINTS, "any"))
    assert (report / "report-1deg.json").is_file()
    md = (report / "report.md").read_text()
    assert "boosted trees (paper)" in md and "chance" in md
    assert (report / "roc.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_evaluate_without_data_is_a_one_line_error(tmp_path_factory: pytest.TempPathFactory) -> None:
    models = trained_models(tmp_path_factory)
    result = taskqp("observer", "evaluate", str(models), "--out", str(models / "r"), check=False)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "--free" in result.stderr
