"""taskqp.protocol.AcceptanceWindow, rule by rule (docs/protocol.md, "Accepting a command")."""

from __future__ import annotations

import numpy as np
import pytest

from taskqp import protocol as p
from tests.sim.rawclient import LAYOUT, command_bytes

DT = 0.012
Q = np.zeros(LAYOUT.n)


def _window(newest: int = 9, window: int = p.COMMAND_WINDOW) -> p.AcceptanceWindow:
    w = p.AcceptanceWindow(LAYOUT, window)
    for k in range(newest + 1):
        w.published(k, k * DT, 1000 + k)
    return w


@pytest.mark.parametrize(
    ("seq", "stamp", "reason"),
    [
        (10, 10 * DT, "future"),
        (2**63, 9 * DT, "future"),
        (2**64 - 1, 9 * DT, "future"),
        (6, 6 * DT, "stale"),  # 9 − 3: outside the realtime window
        (9, float("nan"), "stamp"),
        (9, 8 * DT, "stamp"),
        (0, -0.0, "stale"),
    ],
)
def test_commands_that_answer_no_recent_state_are_refused_by_reason(
    seq: int, stamp: float, reason: str
) -> None:
    w = _window()
    admission = w.admit(command_bytes(seq, stamp, Q))
    assert (admission.command, admission.reason) == (None, reason)
    assert w.counters.reasons[reason] == w.counters.refused == 1


def test_minus_zero_is_not_the_stamp_zero() -> None:
    w = _window(newest=0)
    assert w.admit(command_bytes(0, -0.0, Q)).reason == "stamp"
    assert w.admit(command_bytes(0, 0.0, Q)).command is not None


def test_one_answer_per_state_and_never_an_older_one() -> None:
    w = _window()
    assert w.admit(command_bytes(8, 8 * DT, Q)).command is not None
    assert w.admit(command_bytes(8, 8 * DT, Q)).reason == "duplicate"
    assert w.admit(command_bytes(7, 7 * DT, Q)).reason == "stale"  # in the window, but older than 8
    assert w.admit(command_bytes(9, 9 * DT, Q)).command is not None
    assert (w.last_accepted, w.counters.refused) == (9, 2)


def test_lockstep_accepts_only_the_awaited_state() -> None:
    w = _window(window=1)
    assert w.admit(command_bytes(8, 8 * DT, Q)).reason == "stale"
    assert w.admit(command_bytes(9, 9 * DT, Q)).command is not None


def test_an_answer_refused_for_its_content_still_names_its_state() -> None:
    """Lockstep ends the wait on it (and holds); the reason is the content's."""
    w = _window(window=1)
    bad = Q.copy()
    bad[0] = np.inf
    for data, reason in (
        (command_bytes(9, 9 * DT, bad), "non_finite"),
        (command_bytes(9, 9 * DT, Q, flags=2), "reserved"),
        (command_bytes(9, 9 * DT, Q, reserved=1), "reserved"),
        (command_bytes(9, 9 * DT, Q)[:-8], "malformed"),
    ):
        admission = w.admit(data)
        assert (admission.command, admission.reason, admission.answers) == (None, reason, 9)
    assert w.admit(command_bytes(9, 9 * DT, Q, version=1)).answers is None  # not an answer: version
    assert w.counters.reasons["version"] == 1 and w.last_accepted == -1


def test_touches_may_share_a_state_and_look_further_back() -> None:
    w = _window(newest=100)
    touch = p.TouchMsg("Head", np.zeros(3), np.array([1.0, 0, 0]), 0.5, 0.1)
    assert isinstance(w.admit_touch(p.encode_touch(touch, 50, 50 * DT), ["Head"]), p.TouchMsg)
    assert isinstance(w.admit_touch(p.encode_touch(touch, 50, 50 * DT), ["Head"]), p.TouchMsg)
    old = w.admit_touch(p.encode_touch(touch, 100 - p.TOUCH_WINDOW, (100 - p.TOUCH_WINDOW) * DT), ["Head"])
    assert isinstance(old, p.ProtocolError) and old.reason == "stale"
    assert (w.counters.touches, w.counters.touches_refused) == (2, 1)
