"""The behaviour registry: every action the robot can choose, keyed by its name.

One :class:`BehaviourSpec` says everything the rest of the DMS needs to know about an action: the
behaviour class that runs it, its parameter dataclass (the ``[dms.behaviours.<action>]`` config
table), the user positions where it may be chosen, its label in reports, and its effects on the
drives (which drives it lowers while it runs, which it satiates when it completes). The learning
table, the allowed-action mask, the config parser, the traces and reports, the Gymnasium action
space and ``mini policy show`` all read this registry, so adding an action is one file that calls
:func:`register_behaviour` (``docs/extending.md``, "A behaviour").

The order of the actions everywhere (Q-table rows, the Gymnasium action indices) is the paper's
three first, in the order of its Table 3 (:data:`PAPER_ACTIONS`, whatever order their modules
load in), then the others in the order they were registered.
"""

from __future__ import annotations

import dataclasses
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from dms.behaviours.base import Behaviour
from dms.plugin_registry import SpecRegistry
from dms.user_position import UserPosition
from mini_hw.devices import DEVICE_KINDS

POSITION_NAMES: tuple[str, ...] = tuple(p.value for p in UserPosition)
"""absent, far, sitting, near, standing_up (section 6.1.2)."""
RESERVED = frozenset({"none"})
"""Names an action cannot take: ``none`` is the trace's "no action" and the idle pseudo-action."""

BehaviourFactory = Callable[[Any, random.Random], Behaviour]


@dataclass(frozen=True)
class NoParams:
    """The parameters of a behaviour that has none (an empty config table)."""


@dataclass(frozen=True)
class BehaviourSpec:
    """How the DMS knows one action (see the module docstring)."""

    action: str
    """The name in the Q-table, the trace, the config (``[dms.behaviours.<action>]``)."""
    behaviour: BehaviourFactory
    """Builds the running behaviour: ``behaviour(params, rng)`` (usually the class itself)."""
    params: type = NoParams
    """A frozen dataclass with defaults for every field: the ``[dms.behaviours.<action>]`` table."""
    label: str = ""
    """How reports name it (default: the action name with spaces, capitalised)."""
    allowed: tuple[str, ...] = POSITION_NAMES
    """The user positions where the robot may choose it (``[dms.learning] allowed`` overrides)."""
    lowers: tuple[str, ...] = ()
    """Drives (by name) that fall at their ``fall_points`` while it runs with ``lowering`` set."""
    satiates: tuple[str, ...] = ()
    """Drives (by name) set to 0 when it completes."""
    needs: tuple[str, ...] = ()
    """The robot's devices (slots: ``speaker``, ``tablet``...) whose outputs *are* the action: when
    one fails the behaviour ends and its decision is not learned. Every other output only decorates
    it (called through :meth:`~dms.behaviours.base.Behaviour.decorate`; ``docs/dms.md``)."""

    def __post_init__(self) -> None:
        if not self.action.isidentifier() or self.action in RESERVED:
            raise ValueError(f"behaviour name {self.action!r} must be an identifier other than 'none'")
        if not callable(self.behaviour):
            raise ValueError(f"behaviour {self.action!r}: behaviour must be a class or factory")
        if not dataclasses.is_dataclass(self.params) or not isinstance(self.params, type):
            raise ValueError(f"behaviour {self.action!r}: params must be a dataclass class")
        unknown = sorted(set(self.allowed) - set(POSITION_NAMES))
        if unknown or not self.allowed:
            raise ValueError(
                f"behaviour {self.action!r}: allowed must name positions among {', '.join(POSITION_NAMES)}"
                f"{f', got {unknown}' if unknown else ''}"
            )
        unknown_devices = sorted(set(self.needs) - set(DEVICE_KINDS))
        if unknown_devices:
            raise ValueError(f"behaviour {self.action!r}: needs names no device slot ({', '.join(unknown_devices)}; "
                             f"the slots: {', '.join(DEVICE_KINDS)})")  # fmt: skip
        if not self.label:
            object.__setattr__(self, "label", self.action.replace("_", " ").capitalize())

    def make(self, params: Any, rng: random.Random) -> Behaviour:
        """A new running behaviour for one decision."""
        return self.behaviour(params, rng)


PAPER_ACTIONS: tuple[str, ...] = ("play_game", "attract_attention", "sleep")
def _rank(action: str) -> int:
    return PAPER_ACTIONS.index(action) if action in PAPER_ACTIONS else len(PAPER_ACTIONS)


_REGISTRY: SpecRegistry[BehaviourSpec] = SpecRegistry("behaviour", rank=_rank, lookup="action")
"""The paper's actions first, the others in registration order."""


def register_behaviour(spec: BehaviourSpec) -> BehaviourSpec:
    """Add ``spec`` (once: registering another behaviour under a taken name is an error)."""
    return _REGISTRY.add(spec.action, spec)


def unregister_behaviour(action: str) -> None:
    """Remove a registered action (tests and plugins that are unloaded); unknown names are ignored."""
    _REGISTRY.remove(action)


def behaviour_specs() -> Mapping[str, BehaviourSpec]:
    """Every registered action, in registration order (a copy)."""
    return _REGISTRY.copy()


def behaviour_spec(action: str) -> BehaviourSpec:
    return _REGISTRY.get(action)


def action_names() -> tuple[str, ...]:
    return _REGISTRY.names()


def action_label(action: str) -> str:
    """The report label of ``action`` (``-`` for ``none``, the name itself when unknown)."""
    if action in RESERVED:
        return "-"
    spec = _REGISTRY.find(action)
    return spec.label if spec is not None else action


def default_allowed() -> dict[str, tuple[str, ...]]:
    """``{position: actions allowed there}`` from the registrations (``[dms.learning] allowed``)."""
    return {p: tuple(a for a, s in _REGISTRY.items() if p in s.allowed) for p in POSITION_NAMES}
