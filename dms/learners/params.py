"""The ``[dms.learners]`` table: the parameters of every registered learner, by name.

``[dms.learners."dyna-q+"] planning_steps = 20`` sets Dyna-Q+'s; which learner runs is
``[dms.learning] algorithm``. A learner's table is its :class:`~dms.learners.LearnerSpec`'s
parameter dataclass, parsed by the same parser as every config table (each number's range is in
its type), so an unknown learner or key is one config error naming it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dms.learners.registry import learner_specs
from dms.plugin_params import RegisteredParams


class LearnerParams(RegisteredParams):
    """Every registered learner's parameters (its defaults unless the config sets them)."""

    kind, table = "learner", "learners"

    @classmethod
    def registered(cls) -> Mapping[str, Any]:
        return learner_specs()

    def __eq__(self, other: object) -> bool:
        return isinstance(other, LearnerParams) and self._values == other._values

    def __hash__(self) -> int:
        return hash(tuple(self._values.items()))
