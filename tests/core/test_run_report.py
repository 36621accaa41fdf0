"""`taskqp run` says how a run went: a warning at the first solver failure, a summary, an exit code
that fails a run whose solver mostly failed, and a progress bar on a terminal for long runs."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import signal
import struct
import subprocess
import termios
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from taskqp.config import load_controller_config
from taskqp.errors import ConfigError
from tests.conftest import taskqp_command

# The fewest iterations allowed and a tolerance out of reach: proxsuite stops short on most steps.
STARVED = """\
robot: pepper
duration: 1.0
solver: {max_iterations: 12, eps_abs: 1.0e-14}
tasks:
  - {type: posture, stiffness: 10.0}
constraints:
  - {type: joint_limits}
plugins:
  - type: posture_sequence
    waypoints:
      - {at: 0.0, target: {LShoulderPitch: -0.6, LShoulderRoll: 0.6, LElbowRoll: -1.0}}
"""


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*taskqp_command(), *args], capture_output=True, text=True, timeout=120)


def test_a_mostly_failed_run_warns_once_summarises_and_exits_1(tmp_path: Path) -> None:
    config = tmp_path / "starved.yaml"
    config.write_text(STARVED)
    log = tmp_path / "log.parquet"
    result = run_cli("run", str(config), "--log", str(log))
    ok = np.asarray(pq.read_table(log)["solver.ok"])
    held, steps = int(np.sum(ok == 0)), len(ok)
    assert held > 0.5 * steps  # the scenario: most steps fail
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 2, result.stderr  # one warning for all the failures, one error
    assert lines[0].startswith(f"taskqp: warning: solver failed at t = {np.argmin(ok) * 0.012:.3f} s")
    assert "PROXQP_MAX_ITER_REACHED" in lines[0]
    share = 100 * held / steps
    assert lines[1] == (
        f"taskqp: error: the solver failed on {share:.1f} % of the steps, more than "
        f"max_failed_share = 0.05 ({config})"
    )
    assert f"solver failed on {held} of {steps} steps ({share:.1f} %" in result.stdout
    longest = max(len(r) for r in "".join("x" if v == 0 else " " for v in ok).split())
    assert f"longest {longest} in a row" in result.stdout
    relaxed = np.asarray(pq.read_table(log)["solver.relaxed_rows"])
    assert f"relaxed rows: {int(relaxed.sum())} in {int(np.count_nonzero(relaxed))} steps" in result.stdout
    assert result.returncode == 1


def test_the_failed_share_is_a_config_key(tmp_path: Path) -> None:
    config = tmp_path / "starved.yaml"
    config.write_text(STARVED + "max_failed_share: 1.0\n")
    result = run_cli("run", str(config))
    assert result.returncode == 0, result.stderr
    assert "solver failed on" in result.stdout and result.stderr.count("taskqp: warning:") == 1
    config.write_text(STARVED + "max_failed_share: 1.5\n")
    with pytest.raises(ConfigError, match="max_failed_share: Input should be less than or equal to 1"):
        load_controller_config(config)


def test_a_good_run_exits_0_with_no_failures() -> None:
    from tests.conftest import ETC

    result = run_cli("run", str(ETC / "pepper_posture_kinematic.yaml"), "--duration", "1", "--log", "")
    assert result.returncode == 0 and result.stderr == ""
    assert "solver failures: 0 of 83 steps; relaxed rows: 0 in 0 steps" in result.stdout


def read_some(fd: int) -> bytes:
    """What the terminal has within 0.1 s; b"" once the child's side is closed and read to the end."""
    if not select.select([fd], [], [], 0.1)[0]:
        return b""
    try:
        return os.read(fd, 4096)
    except OSError:  # EIO: closed
        return b""


def on_a_terminal(args: list[str], *, until: str | None, limit: float = 90.0) -> str:
    """Run ``taskqp`` on a pseudo-terminal; with ``until``, Ctrl+C it once that text has appeared."""
    main, child = pty.openpty()
    fcntl.ioctl(child, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # rows, columns
    process = subprocess.Popen([*taskqp_command(), *args], stdin=child, stdout=child, stderr=child)
    os.close(child)
    out = b""
    deadline = time.monotonic() + limit
    interrupted = False
    while time.monotonic() < deadline and process.poll() is None:
        if until is not None and not interrupted and until.encode() in out:
            process.send_signal(signal.SIGINT)
            interrupted = True
        out += read_some(main)
    process.wait(10)
    while chunk := read_some(main):  # what is left after the exit
        out += chunk
    os.close(main)
    return out.decode(errors="replace")


def test_a_long_run_shows_progress_on_a_terminal_and_a_short_one_does_not() -> None:
    from tests.conftest import ETC

    config = str(ETC / "pepper_posture_kinematic.yaml")
    # Without a duration the run goes on until Ctrl+C: the bar counts steps once 3 s have passed.
    text = on_a_terminal(["run", config, "--log", "", "--duration", "100000"], until="step/s]")
    bars = re.findall(r"(\d+)/8333333 \[", text)
    assert bars and int(bars[-1]) > 0, text
    ran = re.search(r"ran (\d+) steps", text)
    assert ran is not None and int(ran.group(1)) >= int(bars[-1]), text
    short = on_a_terminal(["run", config, "--log", "", "--duration", "1"], until=None)
    assert "ran 83 steps" in short and "step/s" not in short, short
