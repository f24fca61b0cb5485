"""The command history every fake keeps, stamped with the injected clock's time."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Command:
    """One call a fake received: clock time ``t``, the operation's name and its arguments."""

    t: float
    name: str
    args: dict[str, Any] = field(default_factory=dict)


class CommandLog:
    """An append-only list of :class:`Command`, with the queries tests need."""

    def __init__(self) -> None:
        self._items: list[Command] = []

    def record(self, t: float, name: str, **args: Any) -> Command:
        command = Command(t, name, args)
        self._items.append(command)
        return command

    def filter(self, name: str) -> list[Command]:
        """Every command called ``name``, oldest first."""
        return [c for c in self._items if c.name == name]

    def last(self, name: str | None = None) -> Command | None:
        """The newest command (called ``name``, if given), or None."""
        for command in reversed(self._items):
            if name is None or command.name == name:
                return command
        return None

    def names(self) -> list[str]:
        return [c.name for c in self._items]

    def since(self, t: float) -> list[Command]:
        """Commands recorded at or after clock time ``t``."""
        return [c for c in self._items if c.t >= t]

    def clear(self) -> None:
        self._items.clear()

    def __iter__(self) -> Iterator[Command]:
        return iter(list(self._items))

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index: int) -> Command:
        return self._items[index]

    def __repr__(self) -> str:
        return f"CommandLog({len(self._items)} commands)"
