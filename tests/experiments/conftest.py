"""The raw-threshold observer stand-in, registered as ``contact_observer`` for these tests (in this
process and in the subprocesses they start) only while the real plugin is not installed: once it is
(issue 7's ``taskqp_plugins.observer``), the tests run the shipped experiments with it unchanged."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from taskqp.registry import registry
from tests.compliance.stand_in import install_raw_observer
from tests.conftest import ROOT


@pytest.fixture
def raw_observer(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> Iterator[dict[str, str]]:
    """Yields the environment for subprocesses that must see it."""
    registry.cache_clear()
    if "contact_observer" in registry("plugins"):
        yield dict(os.environ)
        return
    root = install_raw_observer(tmp_path_factory.mktemp("stand_in"))
    monkeypatch.syspath_prepend(str(root))
    registry.cache_clear()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), str(ROOT)])}
    yield env
    registry.cache_clear()
