"""The soak run, short (scripts/soak.py runs for an hour outside CI): a realtime robot process driven
by `taskqp run` for one minute keeps its cycle clock, its memory and its commands."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SOAK = Path(__file__).resolve().parents[2] / "scripts" / "soak.py"


def test_one_minute_of_realtime_control_keeps_clock_memory_and_commands() -> None:
    # A minute cannot resolve 100 µs/min of drift on a loaded machine; 1 ms/min still catches a clock
    # that restarts its schedule after a stall (12 ms per lost cycle).
    run = subprocess.run(
        [sys.executable, str(SOAK), "--minutes", "1", "--max-drift", "1000"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    print(run.stdout)
    assert run.returncode == 0 and run.stdout.rstrip().endswith("OK"), run.stdout + run.stderr
