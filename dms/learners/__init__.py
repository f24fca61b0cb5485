"""Learning algorithms as plug-ins, chosen by ``[dms.learning] algorithm``.

- :mod:`dms.learners.registry`: :class:`LearnerSpec`, :func:`register_learner`, the
  :class:`UserLearner` protocol (what a learner does with one real decision, and its saved state);
- :mod:`dms.learners.q`: ``q``, the paper's one-step Q-learning (the default);
- :mod:`dms.learners.dyna_q_plus`: ``dyna-q+``, a learned model of the user and planning on it
  (Maroto-Gómez et al., IEEE Access 9, 2021; Sutton and Barto, section 8.3);
- :mod:`dms.learners.params`: the ``[dms.learners."<name>"]`` tables.

Importing this package registers the built-in learners, then the modules named by the
``dms.learners`` entry-point group of installed distributions, exactly as :mod:`dms.behaviours`
does for actions: a new learner is one module that calls :func:`register_learner`, declared under
``[project.entry-points."dms.learners"]`` (``docs/extending.md``, "A learner").
"""

from __future__ import annotations

from dms.learners.dyna_q_plus import DynaQPlus, DynaQPlusParams
from dms.learners.params import LearnerParams
from dms.learners.q import QLearning
from dms.learners.registry import (
    DEFAULT_LEARNER,
    LearnerSpec,
    NoParams,
    UserLearner,
    learner_names,
    learner_spec,
    learner_specs,
    register_learner,
    unregister_learner,
)
from mini_hw.registry import load_plugin_modules

ENTRY_POINT_GROUP = "dms.learners"


class LearnerPluginError(ValueError):
    """A learner module named by the entry-point group failed to load."""


def _load_entry_points() -> None:
    load_plugin_modules(ENTRY_POINT_GROUP, what="learner", error=LearnerPluginError)


_load_entry_points()

__all__ = [
    "DEFAULT_LEARNER",
    "DynaQPlus",
    "DynaQPlusParams",
    "LearnerParams",
    "LearnerPluginError",
    "LearnerSpec",
    "NoParams",
    "QLearning",
    "UserLearner",
    "learner_names",
    "learner_spec",
    "learner_specs",
    "register_learner",
    "unregister_learner",
]
