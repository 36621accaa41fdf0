"""Ctrl+C and SIGTERM as a request to stop between control steps, not an exception mid-step."""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType


@contextmanager
def stop_on_signals() -> Iterator[Callable[[], bool]]:
    """Within the block, SIGINT and SIGTERM only set a flag; yields the function that reads it.

    The loop then ends at a step boundary, so logs are closed and child processes reaped. The
    previous handlers are restored on exit."""
    requested = False

    def on_signal(signum: int, frame: FrameType | None) -> None:
        nonlocal requested
        requested = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield lambda: requested
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
