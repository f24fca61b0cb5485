"""A registry of plug-in specs by name: the DMS's actions (:mod:`dms.behaviours.registry`) and
learners (:mod:`dms.learners.registry`).

A name is registered once (another spec under a taken name is an error; the same one again is
not), the specs are kept in a stable order (the paper's first, by ``rank``, then registration
order), and an unknown name is one ``ValueError`` listing the known ones. Imports nothing of the
DMS, so the registries can be read while ``dms.params`` is being built.
"""

from __future__ import annotations

from collections.abc import Callable, ItemsView
from typing import Generic, TypeVar

S = TypeVar("S")


class SpecRegistry(Generic[S]):
    """Specs by name, in ``rank`` order (a stable sort of the registration order)."""

    def __init__(self, kind: str, rank: Callable[[str], int], *, lookup: str | None = None) -> None:
        self.kind = kind
        """One spec in the errors' words (``"behaviour"``, ``"learner"``)."""
        self.lookup = lookup or kind
        """What an unknown name is called when looked up (``"action"`` for behaviours)."""
        self._rank = rank
        self._specs: dict[str, S] = {}

    def add(self, name: str, spec: S) -> S:
        """Register ``spec`` under ``name`` (once: another spec under a taken name is an error)."""
        existing = self._specs.get(name)
        if existing is not None and existing != spec:
            raise ValueError(f"a {self.kind} named {name!r} is already registered")
        self._specs[name] = spec
        ordered = sorted(self._specs.items(), key=lambda item: self._rank(item[0]))
        self._specs.clear()
        self._specs.update(ordered)
        return spec

    def remove(self, name: str) -> None:
        """Unregister ``name`` (tests, unloaded plug-ins); an unknown name is ignored."""
        self._specs.pop(name, None)

    def copy(self) -> dict[str, S]:
        return dict(self._specs)

    def get(self, name: str) -> S:
        try:
            return self._specs[name]
        except KeyError:
            raise ValueError(f"unknown {self.lookup} {name!r} (known: {', '.join(self._specs)})") from None

    def find(self, name: str) -> S | None:
        return self._specs.get(name)

    def names(self) -> tuple[str, ...]:
        return tuple(self._specs)

    def items(self) -> ItemsView[str, S]:
        return self._specs.items()
