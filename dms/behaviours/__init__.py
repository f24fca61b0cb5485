"""The robot's actions as behaviours that really drive the HAL, and the registry that lists them.

- :mod:`dms.behaviours.base`: :class:`Behaviour`, :class:`Context`, :class:`Status`;
- :mod:`dms.behaviours.registry`: :class:`BehaviourSpec` and :func:`register_behaviour`;
- the paper's three actions (section 6.2), each one file that registers itself:
  :mod:`~dms.behaviours.play_game`, :mod:`~dms.behaviours.attract_attention`,
  :mod:`~dms.behaviours.sleep`.

Importing this package registers the paper's three first (in the paper's order, which is the
order of the Q-table rows), then every other module of this package (by name), then the modules
named by the ``dms.behaviours`` entry-point group of installed distributions. A new action is
therefore one file: a module in this package, or a module of another distribution declared under
``[project.entry-points."dms.behaviours"]``.
"""

from __future__ import annotations

import importlib
import pkgutil

from dms.behaviours.attract_attention import AttractAttention, AttractParams
from dms.behaviours.base import Behaviour, Context, Status
from dms.behaviours.play_game import GameRecord, PlayGame, PlayGameParams
from dms.behaviours.registry import (
    POSITION_NAMES,
    BehaviourSpec,
    NoParams,
    action_label,
    action_names,
    behaviour_spec,
    behaviour_specs,
    default_allowed,
    register_behaviour,
    unregister_behaviour,
)
from dms.behaviours.sleep import Sleep, SleepParams
from mini_hw.registry import load_plugin_modules

ENTRY_POINT_GROUP = "dms.behaviours"
_INFRASTRUCTURE = frozenset({"base", "registry", "play_game", "attract_attention", "sleep"})


class BehaviourPluginError(ValueError):
    """A behaviour module named by the entry-point group failed to load."""


def _load_package_modules() -> None:
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name not in _INFRASTRUCTURE and not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")


def _load_entry_points() -> None:
    load_plugin_modules(ENTRY_POINT_GROUP, what="behaviour", error=BehaviourPluginError)


_load_package_modules()
_load_entry_points()

__all__ = [
    "POSITION_NAMES",
    "AttractAttention",
    "AttractParams",
    "Behaviour",
    "BehaviourPluginError",
    "BehaviourSpec",
    "Context",
    "GameRecord",
    "NoParams",
    "PlayGame",
    "PlayGameParams",
    "Sleep",
    "SleepParams",
    "Status",
    "action_label",
    "action_names",
    "behaviour_spec",
    "behaviour_specs",
    "default_allowed",
    "register_behaviour",
    "unregister_behaviour",
]
