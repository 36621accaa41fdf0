"""`taskqp experiment` and `taskqp plot` end to end over Zenoh (short runs of the shipped experiments):
metrics.json per seed and aggregated, taken from the truth columns of the logs written; one-line errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from taskqp.experiment.cli import resolve
from taskqp.experiment.config import ExperimentConfig

TASKQP = [sys.executable, "-m", "taskqp.cli"]


def taskqp(*args: str, env: dict[str, str], timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*TASKQP, *args], capture_output=True, text=True, timeout=timeout, env=env)


def truth_sum(log: Path, kind: str) -> np.ndarray:
    table = pq.read_table(log)
    columns = [c for c in table.column_names if c.startswith(f"interface.truth.{kind}.")]
    return np.nansum([table[c].to_numpy() for c in columns], axis=0)  # NaN: a truth that did not arrive


@pytest.fixture(scope="module")
def stop_on_contact(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """One short run of the shipped first experiment (15 robot processes), for the tests that read it."""
    out = tmp_path_factory.mktemp("stop_on_contact")
    result = taskqp(
        "experiment", "stop_on_contact", "--duration", "3.2", "--out", str(out), env=dict(os.environ)
    )
    assert result.returncode == 0, result.stderr
    return out, result.stdout


def test_stop_on_contact_short(stop_on_contact: tuple[Path, str]) -> None:
    tmp_path, stdout = stop_on_contact
    assert "| pitch 0.8 | observer off |" in stdout
    document = json.loads((tmp_path / "metrics.json").read_text())
    assert len(document["runs"]) == 3 * 5 and document["seeds"] == 1
    for run in document["runs"]:
        force = truth_sum(Path(run["log"]), "contact")
        m = run["metrics"]
        if run["condition"] != "observer off":  # the learned observers predict ε_exp, the raw one does not
            eps_exp = pq.read_table(run["log"])["contact_observer.eps_exp.LShoulderRoll"].to_numpy()
            assert (np.abs(eps_exp).max() > 0.0) == (run["condition"] != "raw threshold"), run["condition"]
        assert (
            m["truth_missing"] == np.isnan(pq.read_table(run["log"])["interface.truth.contact.l_wrist"]).sum()
        )
        assert m["peak_contact_N"] == force.max()
        assert m["contact_impulse_Ns"] == np.float64(force.sum() * 0.012)
        if run["condition"] == "observer off":  # the arm opens from 1.5 s and reaches the back
            assert 1.8 < m["first_contact_s"] < 3.0 and m["peak_contact_N"] > 3.0
            assert m["detection_delay_ms"] is None  # no observer: no detection figure
        if run["condition"] == "learned observer":  # it stops the arm at the back: a detection
            assert m["detection_delay_ms"] is not None and m["detection_delay_ms"] < 200.0
    aggregate = document["aggregate"]["pitch 0.8"]["observer off"]
    assert aggregate["peak_contact_N"] == next(
        r["metrics"]["peak_contact_N"]
        for r in document["runs"]
        if r["case"] == "pitch 0.8" and r["condition"] == "observer off"
    )
    assert {p.name for p in tmp_path.glob("*.png")} == {"pitch_0.5.png", "pitch_0.8.png", "pitch_1.1.png"}


def test_guided_compliance_short_two_seeds(tmp_path: Path, env: dict[str, str]) -> None:
    result = taskqp(
        "experiment",
        "guided_compliance",
        "--duration",
        "10",
        "--seeds",
        "2",
        "--out",
        str(tmp_path),
        env=env,
    )
    assert result.returncode == 0, result.stderr
    document = json.loads((tmp_path / "metrics.json").read_text())
    assert len(document["runs"]) == 2 * len(ExperimentConfig.load(resolve("guided_compliance")).conditions)
    by_seed: dict[int, list[float]] = {}
    for run in document["runs"]:
        m = run["metrics"]
        scenario = yaml.safe_load((Path(run["log"]).parent / "scenario.yaml").read_text())
        assert m["pushes"] == len(scenario["touches"]) >= 2
        assert m["push_impulse_Ns"] == np.float64(truth_sum(Path(run["log"]), "external").sum() * 0.012)
        by_seed.setdefault(run["seed"], []).append(m["pushes"])
        assert 0.0 <= m["detected_share"] <= 1.0 and m["free_minutes"] > 0.0
    assert by_seed[0] != by_seed[1] or document["runs"][0]["metrics"] != document["runs"][5]["metrics"]
    pooled = document["aggregate"]["random set-points"]["compliance"]
    runs = [r["metrics"] for r in document["runs"] if r["condition"] == "compliance"]
    assert pooled["false_per_min"] == sum(m["false_detections"] for m in runs) / sum(
        m["free_minutes"] for m in runs
    )


def test_plot_globs_and_errors(
    stop_on_contact: tuple[Path, str], tmp_path: Path, env: dict[str, str]
) -> None:
    log = stop_on_contact[0] / "seed-0" / "pitch_0.8" / "raw_threshold" / "log.parquet"
    out = tmp_path / "r.png"
    result = taskqp("plot", str(log), "contact_observer.r.*", "q_d.LShoulderRoll", "--out", str(out), env=env)
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 10_000
    bad = taskqp("plot", str(log), "contact_observr.*", env=env)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [f"taskqp: error: {log}: no column matches 'contact_observr.*'"]
    missing = taskqp("plot", str(tmp_path / "nope.parquet"), "t", env=env)
    assert missing.returncode == 2 and "nope.parquet: file not found" in missing.stderr


def test_experiment_errors_are_one_line(tmp_path: Path, env: dict[str, str]) -> None:
    unknown = taskqp("experiment", "nope", env=env)
    assert unknown.returncode == 2 and "Traceback" not in unknown.stderr
    shipped = ", ".join(sorted(f.stem for f in Path("etc/experiments").glob("*.yaml")))
    assert "stop_on_contact" in shipped
    assert f"no experiment named 'nope' (known: {shipped};" in unknown.stderr
    broken = yaml.safe_load(Path("etc/experiments/guided_compliance.yaml").read_text())
    broken["conditions"][0]["plugins"][1]["gains"] = {"LShoulderPitch": {"K_c": -1, "K_v": 0}}
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(broken))
    result = taskqp("experiment", str(path), "--out", str(tmp_path / "out"), env=env)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert f"{path}: conditions[0].plugins[1].gains.LShoulderPitch.K_c: " in result.stderr
    assert not (tmp_path / "out" / "seed-0").exists()  # refused before any robot process started
