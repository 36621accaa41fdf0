"""The Parquet log: written off the control thread, and every row kept however the run ends."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from taskqp.config import ControllerConfig
from taskqp.controller import Controller
from tests.conftest import ETC, taskqp_command

CONFIG: dict[str, Any] = {
    "robot": "pepper",
    "tasks": [{"type": "posture", "stiffness": 10.0}],
    "constraints": [{"type": "joint_limits"}],
    "log": {"flush_every": 20},
}


def assert_every_row(log: Path, steps: int) -> None:
    table = pq.read_table(log)
    assert table.num_rows == steps
    np.testing.assert_array_equal(np.asarray(table["iteration"]), np.arange(steps))


def test_the_control_thread_never_writes_parquet(tmp_path: Path) -> None:
    """A profiler on the control thread sees every Python function it calls during the steps:
    none of pyarrow's; the row groups are written by the log's own thread."""
    log = tmp_path / "log.parquet"
    ctrl = Controller(ControllerConfig.model_validate(CONFIG), log_path=str(log))
    ctrl.start()
    called: set[str] = set()

    def profile(frame: FrameType, event: str, arg: Any) -> None:
        if event in ("call", "c_call"):
            called.add(frame.f_code.co_filename if event == "call" else repr(arg))

    sys.setprofile(profile)
    try:
        for _ in range(105):  # five full blocks handed over
            ctrl.step()
    finally:
        sys.setprofile(None)
    writers = [t.name for t in threading.enumerate() if t.name == "taskqp-log"]
    ctrl.stop()
    assert writers == ["taskqp-log"]
    assert not [c for c in called if "pyarrow" in c or "parquet" in c.lower()], sorted(called)
    assert_every_row(log, 105)


SCRIPT = """\
import sys
from taskqp.config import ControllerConfig
from taskqp.controller import Controller
ctrl = Controller(ControllerConfig.model_validate({config!r}), log_path={log!r})
ctrl.start()
for _ in range(123):
    ctrl.step()
{ending}
"""


@pytest.mark.parametrize(
    "ending", ["sys.exit(0)  # no stop()", "raise RuntimeError('a bug above the controller')"]
)
def test_a_program_that_never_stops_the_controller_keeps_every_row(tmp_path: Path, ending: str) -> None:
    log = tmp_path / "log.parquet"
    script = SCRIPT.format(config=CONFIG, log=str(log), ending=ending)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == (0 if "exit" in ending else 1), result.stderr
    assert_every_row(log, 123)  # 6 blocks of 20 handed over, 3 rows still in the last one


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_run_keeps_every_row(tmp_path: Path, sig: int) -> None:
    log = tmp_path / "log.parquet"
    config = tmp_path / "ctrl.yaml"
    text = (ETC / "pepper_posture_kinematic.yaml").read_text()
    config.write_text(text.replace("duration: 6.0", "duration: 100000.0") + "  flush_every: 37\n")
    process = subprocess.Popen(
        [*taskqp_command(), "run", str(config), "--log", str(log)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 90
    while not (log.exists() and log.stat().st_size > 20_000) and time.monotonic() < deadline:
        time.sleep(0.1)  # until some row groups are on disk
    process.send_signal(sig)
    out, err = process.communicate(timeout=60)
    ran = re.search(r"ran (\d+) steps", out)
    assert process.returncode == 0 and ran is not None, (out, err)
    steps = int(ran.group(1))
    assert_every_row(log, steps)
