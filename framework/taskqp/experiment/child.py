"""The simulated robot as a child process: ``taskqp sim pepper --lockstep`` on a loopback port."""

from __future__ import annotations

import signal
import subprocess
import sys
from typing import Any


def start_robot_process(
    port: int, seed: int, *args: str, new_session: bool = True, **popen: Any
) -> subprocess.Popen[bytes]:
    """``taskqp sim pepper --lockstep --port PORT --seed SEED *args``, by default in its own process
    group (a terminal's Ctrl+C reaches us, not it); ``popen``: more ``subprocess.Popen`` arguments."""
    command = [sys.executable, "-m", "taskqp.cli", "sim", "pepper", "--lockstep", "--port", str(port)]
    command += ["--seed", str(seed), *args]
    return subprocess.Popen(command, start_new_session=new_session, **popen)


def stop_robot_process(process: subprocess.Popen[bytes], grace: float = 5.0) -> None:
    """SIGTERM, then SIGKILL after ``grace`` s; always reaped."""
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(grace)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
