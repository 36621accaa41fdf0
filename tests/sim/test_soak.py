"""The soak run, short (scripts/soak.py runs for an hour outside CI): a realtime robot process driven
by `taskqp run` for five minutes keeps its cycle clock, its memory and its commands."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SOAK = Path(__file__).resolve().parents[2] / "scripts" / "soak.py"


def test_five_minutes_of_realtime_control_keep_clock_memory_and_commands() -> None:
    """The hour's checks (RSS growth < 10 MB, clock drift < 100 µs/min, no refusal but late answers),
    with missed and late cycles counted, over five minutes of realtime robot time."""
    run = subprocess.run(
        [sys.executable, str(SOAK), "--minutes", "5"],
        capture_output=True,
        text=True,
        timeout=900,  # s: 5 min of run, and start-up on a loaded machine
    )
    print(run.stdout)
    assert run.returncode == 0 and run.stdout.rstrip().endswith("OK"), run.stdout + run.stderr
