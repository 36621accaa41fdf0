"""The simulated robot as a child process: ``taskqp sim pepper --lockstep`` on a loopback port."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path
from typing import IO


def start_robot_process(
    port: int, scenario: Path, seed: int, record: str | None = None, output: IO[bytes] | None = None
) -> subprocess.Popen[bytes]:
    """In its own process group (a terminal's Ctrl+C reaches us, not it); ``output``: its stdout/stderr."""
    command = [sys.executable, "-m", "taskqp.cli", "sim", "pepper", "--lockstep", "--port", str(port)]
    command += ["--seed", str(seed), "--scenario", str(scenario)]
    if record:
        command += ["--record", record]
    return subprocess.Popen(command, start_new_session=True, stdout=output, stderr=output)


def stop_robot_process(process: subprocess.Popen[bytes], grace: float = 5.0) -> None:
    """SIGTERM, then SIGKILL after ``grace`` s; always reaped."""
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(grace)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
