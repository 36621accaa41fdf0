"""The environment of the ``taskqp`` subprocesses these tests start: the real ``contact_observer``
(registered by the installed package's entry point) with the shipped models."""

from __future__ import annotations

import os

import pytest


@pytest.fixture
def env() -> dict[str, str]:
    return dict(os.environ)
