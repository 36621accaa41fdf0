"""A typed key-value store through which plugins talk without knowing each other (mc_rtc's DataStore)."""

from __future__ import annotations

from typing import Any, TypeVar

from taskqp.errors import TaskqpError

T = TypeVar("T")


class DataStore:
    """Values keyed by string; a key keeps the type it was created with."""

    def __init__(self) -> None:
        self._values: dict[str, Any] = {}
        self._types: dict[str, type] = {}

    def make(self, key: str, value: T) -> T:
        """Create ``key``; creating it twice is an error (two plugins claiming one name)."""
        if key in self._values:
            raise TaskqpError(f"datastore key {key!r} already exists")
        self._values[key] = value
        self._types[key] = type(value)
        return value

    def set(self, key: str, value: Any) -> None:
        """Replace an existing value by one of the same type."""
        expected = self._types.get(key)
        if expected is None:
            raise TaskqpError(f"datastore key {key!r} does not exist (create it with make)")
        if not isinstance(value, expected):
            raise TaskqpError(f"datastore key {key!r} holds {expected.__name__}, got {type(value).__name__}")
        self._values[key] = value

    def get(self, key: str, kind: type[T]) -> T:
        """The value of ``key``, checked to be a ``kind``."""
        try:
            value = self._values[key]
        except KeyError:
            raise TaskqpError(
                f"datastore key {key!r} does not exist (have: {sorted(self._values)})"
            ) from None
        if not isinstance(value, kind):
            raise TaskqpError(f"datastore key {key!r} holds {type(value).__name__}, not {kind.__name__}")
        return value

    def __contains__(self, key: object) -> bool:
        return key in self._values

    def keys(self) -> list[str]:
        return sorted(self._values)
