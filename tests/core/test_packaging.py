"""`pip install .` (not editable) into a fresh virtual environment, then `taskqp demo` outside the
checkout: the configs the demo and the robot process read must come with the package.

Slow (a venv with pinocchio, MuJoCo, Zenoh...; pip's cache and local wheels make it offline), so it
is the one test of its kind.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

from tests.conftest import ROOT

SKIP = shutil.ignore_patterns(
    ".git", ".venv", "out", "build", "dist", "*.egg-info", "__pycache__", ".*_cache"
)


def test_a_non_editable_install_runs_the_demo(tmp_path: Path) -> None:
    source = tmp_path / "src"  # a copy: an in-tree build would leave build/ in the checkout
    shutil.copytree(ROOT, source, ignore=SKIP, symlinks=True)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MUJOCO_GL"] = "egl"
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", str(source)],
        capture_output=True,
        text=True,
        timeout=1500,
        env=env,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    shutil.rmtree(source)  # nothing may be read from a checkout now
    where = subprocess.run(
        [str(python), "-c", "import taskqp; print(taskqp.__file__)"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        check=True,
    )
    assert where.stdout.startswith(str(venv)), where.stdout
    work = tmp_path / "elsewhere"
    work.mkdir()
    demo = subprocess.run(
        [str(venv / "bin" / "taskqp"), "demo", "--out", "demo", "--duration", "8", "--no-video"],
        capture_output=True,
        text=True,
        cwd=work,
        env=env,
        timeout=900,
    )
    assert demo.returncode == 0, demo.stderr[-3000:]
    runs = json.loads((work / "demo" / "metrics.json").read_text())["runs"]
    assert runs and all(pq.read_table(work / run["log"]).num_rows == round(8.0 / 0.012) for run in runs)
    assert (work / "demo" / "random_set-points.png").stat().st_size > 10_000
