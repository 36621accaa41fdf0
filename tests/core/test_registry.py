"""Entry-point registries: real distributions on sys.path, duplicates refused naming both providers."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from taskqp.errors import RegistryError
from taskqp.registry import Registry, registry


def make_dist(root: Path, name: str, entry: str, group: str = "taskqp.tasks") -> Path:
    """A real installed distribution (a dist-info folder) declaring one entry point."""
    info = root / f"{name.replace('-', '_')}-1.0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n{entry}\n")
    return info


def test_duplicate_task_names_both_providers(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    make_dist(tmp_path / "a", "vendor-one", "grip = vendor_one.tasks:Grip")
    make_dist(tmp_path / "b", "vendor-two", "grip = vendor_two.tasks:Grip")
    monkeypatch.setattr(sys, "path", [str(tmp_path / "a"), str(tmp_path / "b"), *sys.path])
    with pytest.raises(RegistryError) as err:
        Registry.from_group("task", "taskqp.tasks")
    message = str(err.value)
    assert "'grip' is registered twice" in message
    assert "vendor-one" in message and "vendor-two" in message


def test_builtins_come_through_entry_points() -> None:
    tasks = registry("tasks")
    assert {"posture", "position", "orientation", "transform", "com"} <= set(tasks.names())
    assert tasks.entry("posture").provider == "taskqp"
    with pytest.raises(RegistryError, match="unknown task 'nope'"):
        tasks.entry("nope")


def test_broken_entry_point_names_its_provider(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    make_dist(tmp_path, "vendor-broken", "broken = vendor_missing.module:Task")
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])
    reg = Registry.from_group("task", "taskqp.tasks")
    with pytest.raises(RegistryError, match="from 'vendor-broken' failed to load"):
        reg.load("broken")


def test_third_party_command_joins_the_cli(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A package adds `taskqp hello` through `taskqp.commands`; taking a core name is refused."""
    from taskqp.cli import main

    (tmp_path / "vendor_cmd.py").write_text(
        "def add(sub):\n"
        "    p = sub.add_parser('hello')\n"
        "    p.set_defaults(func=lambda args: print('hello from vendor') or 0)\n"
    )
    make_dist(tmp_path, "vendor-cmd", "hello = vendor_cmd:add", group="taskqp.commands")
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])
    registry.cache_clear()
    try:
        assert main(["hello"]) == 0
        assert "hello from vendor" in capsys.readouterr().out
        make_dist(tmp_path, "vendor-cmd", "run = vendor_cmd:add", group="taskqp.commands")
        registry.cache_clear()
        assert main(["robots"]) == 2
        assert "command 'run' from 'vendor-cmd' would replace a core command" in capsys.readouterr().err
    finally:
        registry.cache_clear()
