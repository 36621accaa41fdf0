"""Small real datasets and models for the model-side tests, made once per test session.

Data come from ``taskqp observer collect`` (real robot processes over Zenoh, the real controller),
models from ``taskqp observer train`` on them: nothing here is synthetic.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

_made: dict[str, Path] = {}

JOINTS = ("LShoulderPitch", "LElbowRoll")  # two monitored joints keep the tests' training short


def taskqp(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "taskqp.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=900, check=check)


def _once(key: str, factory: pytest.TempPathFactory, *args: str) -> Path:
    if key not in _made:
        out = factory.mktemp(key.replace(":", "-")) / "out"
        taskqp(*args, "--out", str(out))
        _made[key] = out
    return _made[key]


def train_data(factory: pytest.TempPathFactory) -> Path:
    """150 s of free motion (12,500 rows)."""
    return _once("train", factory, "observer", "collect", "--duration", "150", "--seed", "5", "--no-progress")


def free_data(factory: pytest.TempPathFactory) -> Path:
    """40 s of unseen free motion."""
    return _once(
        "free", factory, "observer", "collect", "--scenario", "free", "--duration", "40", "--no-progress"
    )


def touch_data(factory: pytest.TempPathFactory) -> Path:
    """60 s of touch scenario (pushes on a still and a moving arm)."""
    return _once(
        "touch", factory, "observer", "collect", "--scenario", "touch", "--duration", "60", "--no-progress"
    )


def trained_models(factory: pytest.TempPathFactory) -> Path:
    """Every family trained with the full search (subsampled) on the small training set."""
    data = train_data(factory)
    return _once(
        "models",
        factory,
        *(
            "observer",
            "train",
            str(data),
            "--joints",
            *JOINTS,
            "--search-rows",
            "3000",
            "--max-features",
            "4",
        ),
    )
