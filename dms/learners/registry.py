"""The learner registry: every learning algorithm the DMS can use, keyed by its name.

A learner is what turns one real decision (state, action, reward, next state) into changes of a
user's Q-table, and keeps whatever else it needs between decisions (Dyna-Q+'s model and its
"time since last tried" counters). Action *selection* stays the paper's Boltzmann choice on the
Q-table (:mod:`dms.learning`) whatever the learner, so the phases' temperatures mean the same.

One :class:`LearnerSpec` says everything the rest of the DMS needs to know about an algorithm: its
name (``[dms.learning] algorithm = "<name>"``), its parameter dataclass (the
``[dms.learners."<name>"]`` config table, each number with its range declared in the type), and
the factory that builds one user's learner from those parameters. ``mini sim``, ``mini run``,
``mini replay``, the learning database and the Gymnasium baseline all read this registry, so a new
algorithm is one file that calls :func:`register_learner` (``docs/extending.md``, "A learner").

This module imports nothing of the DMS at load time (``dms.params`` reads it while it is being
defined); the learners receive the Q-table and the random generator as arguments.
"""

from __future__ import annotations

import dataclasses
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from dms.plugin_registry import SpecRegistry

if TYPE_CHECKING:
    from dms.learning import QTable

State = tuple[str, str]
"""(dominant motivation or ``none``, user position)."""


class UserLearner(Protocol):
    """One user's learning algorithm: what it does with a real decision, and its saved state."""

    def learn(
        self,
        table: QTable,
        state: State,
        action: str,
        reward: float,
        next_state: State,
        alpha: float,
        rng: random.Random,
    ) -> float | None:
        """Learn one real transition into ``table`` at the phase's learning rate ``alpha``; the new
        Q(state, action), or None when nothing was updated (``alpha = 0``: the exploitation
        phase). Any randomness comes from ``rng`` (the loop's seeded generator, so that
        ``mini replay`` gives the same result)."""
        ...

    def snapshot(self) -> dict[str, Any]:
        """Everything beyond the Q-table, as JSON-able data (``{}``: nothing)."""
        ...

    def restore(self, data: Mapping[str, Any], table: QTable) -> None:
        """Replace the state with ``data`` (what :meth:`snapshot` gave), checked against
        ``table``'s states and actions; ``ValueError`` naming what does not fit."""
        ...


LearnerFactory = Callable[[Any], UserLearner]


@dataclass(frozen=True)
class NoParams:
    """The parameters of a learner that has none (an empty config table)."""


@dataclass(frozen=True)
class LearnerSpec:
    """How the DMS knows one learning algorithm (see the module docstring)."""

    name: str
    """``[dms.learning] algorithm`` and the ``[dms.learners."<name>"]`` table."""
    factory: LearnerFactory
    """Builds one user's learner: ``factory(params)``."""
    params: type = NoParams
    """A frozen dataclass with defaults for every field: the ``[dms.learners."<name>"]`` table."""
    label: str = ""
    """How reports name it (default: the name)."""

    def __post_init__(self) -> None:
        if not self.name or not self.name.isascii() or any(c.isspace() or c in "\"'.[]" for c in self.name):
            raise ValueError(f"learner name {self.name!r} must be non-empty ASCII without spaces, quotes, dots")
        if not callable(self.factory):
            raise ValueError(f"learner {self.name!r}: factory must be callable")
        if not dataclasses.is_dataclass(self.params) or not isinstance(self.params, type):
            raise ValueError(f"learner {self.name!r}: params must be a dataclass class")
        if not self.label:
            object.__setattr__(self, "label", self.name)

    def make(self, params: Any) -> UserLearner:
        """A new learner (nothing learned yet) for one user."""
        return self.factory(params)


DEFAULT_LEARNER = "q"
"""The paper's tabular Q-learning."""
_REGISTRY: SpecRegistry[LearnerSpec] = SpecRegistry("learner", rank=lambda name: name != DEFAULT_LEARNER)
"""The paper's learner first (whatever order the modules load in), then the others in registration order."""


def register_learner(spec: LearnerSpec) -> LearnerSpec:
    """Add ``spec`` (once: registering another learner under a taken name is an error)."""
    return _REGISTRY.add(spec.name, spec)


def unregister_learner(name: str) -> None:
    """Remove a registered learner (tests); unknown names are ignored."""
    _REGISTRY.remove(name)


def learner_specs() -> Mapping[str, LearnerSpec]:
    """Every registered learner, in registration order (a copy)."""
    return _REGISTRY.copy()


def learner_spec(name: str) -> LearnerSpec:
    return _REGISTRY.get(name)


def learner_names() -> tuple[str, ...]:
    return _REGISTRY.names()
