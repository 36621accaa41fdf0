"""Entry-point registries.

Every task, constraint, plugin, robot module and robot interface -- built in or third party -- is
found through a Python entry point group. Nothing built in is special-cased: taskqp's own
``pyproject.toml`` registers its built-ins in the same groups a third-party package would use.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from taskqp.errors import RegistryError

GROUPS = {
    "tasks": "taskqp.tasks",
    "constraints": "taskqp.constraints",
    "plugins": "taskqp.plugins",
    "robots": "taskqp.robots",
    "interfaces": "taskqp.interfaces",
    "commands": "taskqp.commands",  # functions adding a `taskqp` subcommand to an argparse subparsers
}


@dataclass(frozen=True)
class Entry:
    """One registered name: where it comes from and how to load it."""

    name: str
    provider: str  # distribution name, e.g. "taskqp" or "taskqp-example-task"
    target: str  # "module:attr" as written in the entry point
    entry_point: EntryPoint

    def load(self) -> Any:
        try:
            return self.entry_point.load()
        except Exception as exc:  # a broken third-party package must not look like our bug
            raise RegistryError(
                f"entry point {self.name!r} = {self.target!r} from {self.provider!r} failed to load: {exc}"
            ) from exc


class Registry:
    """The entries of one group, with duplicates refused and unknown names explained."""

    def __init__(self, kind: str, group: str, entries: dict[str, Entry]) -> None:
        self.kind = kind
        self.group = group
        self._entries = entries

    @classmethod
    def from_group(cls, kind: str, group: str) -> Registry:
        entries: dict[str, Entry] = {}
        for ep in entry_points(group=group):
            provider = ep.dist.name if ep.dist is not None else "<unknown distribution>"
            entry = Entry(ep.name, provider, ep.value, ep)
            previous = entries.get(ep.name)
            if previous is not None and previous.target != entry.target:
                raise RegistryError(
                    f"{kind} {ep.name!r} is registered twice: {previous.target!r} by {previous.provider!r} "
                    f"and {entry.target!r} by {entry.provider!r}; uninstall one of them"
                )
            entries[ep.name] = entry
        return cls(kind, group, entries)

    def names(self) -> list[str]:
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        return [self._entries[n] for n in self.names()]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def entry(self, name: str) -> Entry:
        try:
            return self._entries[name]
        except KeyError:
            known = ", ".join(self.names()) or "none"
            raise RegistryError(f"unknown {self.kind} {name!r} (registered: {known})") from None

    def load(self, name: str) -> Any:
        return self.entry(name).load()


@cache
def registry(kind: str) -> Registry:
    """The registry for ``kind`` (one of :data:`GROUPS`), read once per process."""
    if kind not in GROUPS:
        raise RegistryError(f"unknown registry kind {kind!r}")
    return Registry.from_group(kind.rstrip("s"), GROUPS[kind])
