"""The soak run, short (scripts/soak.py runs for an hour outside CI): a realtime robot process driven
by `taskqp run` for five minutes keeps its cycle clock, its memory and its commands.

Both processes run under SCHED_FIFO where the machine allows it (root or CAP_SYS_NICE), as a
deployment runs them: beside the rest of the suite on two cores, the normal scheduler delays every
cycle of the robot whenever the suite's heaviest tests run, which is load, not the robot's schedule.
Elsewhere they run under the normal scheduler, whose load the drift's lower-envelope fit tolerates.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

SOAK = Path(__file__).resolve().parents[2] / "scripts" / "soak.py"
RT_PRIORITY = 50  # SCHED_FIFO priority, as scripts/soak.py's docstring suggests for the hour


def _fifo_allowed() -> bool:
    if shutil.which("chrt") is None:
        return False
    probe = subprocess.run(["chrt", "--fifo", str(RT_PRIORITY), "true"], capture_output=True)
    return probe.returncode == 0


def test_five_minutes_of_realtime_control_keep_clock_memory_and_commands() -> None:
    """The hour's checks (RSS growth < 10 MB, clock drift < 100 µs/min, no refusal but late answers),
    with missed and late cycles counted, over five minutes of realtime robot time."""
    priority = ["--rt-priority", str(RT_PRIORITY)] if _fifo_allowed() else []
    print(f"scheduler: {'SCHED_FIFO ' + str(RT_PRIORITY) if priority else 'normal (SCHED_FIFO not allowed)'}")
    run = subprocess.run(
        [sys.executable, str(SOAK), "--minutes", "5", *priority],
        capture_output=True,
        text=True,
        timeout=900,  # s: 5 min of run, and start-up on a loaded machine
    )
    print(run.stdout)
    assert run.returncode == 0 and run.stdout.rstrip().endswith("OK"), run.stdout + run.stderr
