"""The parameters of every registered plug-in of one kind, by name: ``[dms.behaviours]``, ``[dms.learners]``.

Each plug-in (an action, a learner) registers a spec whose ``params`` is its parameter dataclass;
its table in the config is parsed by the same parser as every config table (each number's range
is in its type), so an unknown name or key is one config error naming it. The two kinds differ
only in the registry they read and the words of their errors; :class:`dms.params.BehaviourParams`
and :class:`dms.learners.LearnerParams` are this class over their registries.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any, ClassVar, Self

from mini_hw.params import ParamError, build_params


class RegisteredParams(Mapping[str, Any]):
    """Every registered plug-in's parameters (its defaults unless given), by name."""

    kind: ClassVar[str]
    """One plug-in in the errors' words: ``"behaviour"``, ``"learner"``."""
    table: ClassVar[str]
    """The table's name in the errors' words: ``"behaviours"``, ``"learners"``."""

    @classmethod
    def registered(cls) -> Mapping[str, Any]:
        """The registry's specs, by name, each with a ``params`` dataclass (read at each build:
        a plug-in registered since is included)."""
        raise NotImplementedError

    def __init__(self, values: Mapping[str, Any] | None = None) -> None:
        specs = self.registered()
        given = dict(values or {})
        unknown = sorted(set(given) - set(specs))
        if unknown:
            raise ValueError(f"unknown {self.table} {unknown} (known: {', '.join(specs)})")
        self._specs: dict[str, Any] = dict(specs)
        self._values: dict[str, Any] = {}
        for name, spec in specs.items():
            value = given.get(name)
            if value is None:
                value = spec.params()
            elif not isinstance(value, spec.params):
                raise ValueError(f"{self.table}.{name} must be a {spec.params.__name__}, got {type(value).__name__}")
            self._values[name] = value

    @classmethod
    def from_params_table(cls, table: Any, key: str) -> Self:
        """Build from a config table, one sub-table per plug-in (:func:`mini_hw.params.build_params`'s hook)."""
        if not isinstance(table, Mapping):
            raise ParamError(key, f"expected a table, got {type(table).__name__} {table!r}")
        specs = cls.registered()
        values: dict[str, Any] = {}
        for name, sub in table.items():
            spec = specs.get(name)
            if spec is None:
                raise ParamError(f"{key}.{name}", f"unknown {cls.kind} (known: {', '.join(specs)})")
            if not isinstance(sub, Mapping):
                raise ParamError(f"{key}.{name}", f"expected a table, got {type(sub).__name__} {sub!r}")
            values[name] = build_params(spec.params, sub, prefix=f"{key}.{name}.")
        return cls(values)

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._values!r})"
