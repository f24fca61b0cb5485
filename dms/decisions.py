"""The decision record and the loop's research strategies, kept out of :meth:`DmsLoop.tick`.

- :class:`Decision`: one finished action and what it taught (the Q-learning transition), what
  :class:`~dms.loop.DmsLoop` hands to its ``on_decision`` hook.
- A :class:`Decider` chooses the action of a decision: :class:`BoltzmannDecider` on the user's
  Q-table (the paper), or :class:`ExternalDecider`, which leaves the decision pending for another
  learner (the Gymnasium environment answers it with :meth:`DmsLoop.act`).
- A :class:`NoDominantStrategy` says what a state without a dominant motivation is worth when
  learning (``[dms.learning] no_dominant``, docs/dms.md): :class:`LearnIdling` (``idle``),
  :class:`ZeroValue` (``zero``), :class:`WaitForDecision` (``wait``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from dms.learning import IDLE, NO_MOTIVATION, Learner
from dms.user_position import UserPosition


@dataclass(frozen=True)
class Decision:
    """One finished action and what it taught: the Q-learning transition."""

    user_id: str
    t_start: float
    t_end: float
    state: tuple[str, str]
    action: str
    reward: float
    next_state: tuple[str | None, str]
    completed: bool
    reason: str
    phase: str
    q_after: float | None
    """The new Q value (None when the phase does not learn)."""


DecisionHook = Callable[[Decision], None]


@dataclass(frozen=True)
class OpenDecision:
    """An action being taken (or idling): where and when it began, with the wellbeing then."""

    state: tuple[str, str]
    action: str
    t: float
    wellbeing: float


@dataclass(frozen=True)
class Settled:
    """A held transition that a new decision point closes: what it was and why it ended."""

    opened: OpenDecision
    completed: bool
    reason: str


# -- who chooses ---------------------------------------------------------------------------------
class Decider(Protocol):
    """Chooses the action for a decision in ``state`` (dominant motivation, user position)."""

    def choose(self, state: tuple[str, str], learner: Learner, temperature: float) -> str | None:
        """The action to start, or None to leave the decision pending (:attr:`DmsLoop.pending`)."""
        ...


class BoltzmannDecider:
    """The paper's choice: Boltzmann selection on the user's Q-table at the phase's temperature."""

    def choose(self, state: tuple[str, str], learner: Learner, temperature: float) -> str | None:
        return learner.choose(state[0], state[1], temperature)


class ExternalDecider:
    """Another learner decides: the decision stays pending until :meth:`DmsLoop.act`."""

    def choose(self, state: tuple[str, str], learner: Learner, temperature: float) -> str | None:
        return None


# -- what a state without a dominant motivation is worth ------------------------------------------
class NoDominantStrategy(Protocol):
    """What the loop does about time in which no motivation is dominant (no decision is taken)."""

    def defer(self, opened: OpenDecision, completed: bool, reason: str) -> bool:
        """An action ended and nothing is dominant next: True to hold its transition (see
        :meth:`settle`) instead of learning it now toward a state without a dominant motivation."""
        ...

    def free(self, now: float, position: UserPosition, wellbeing: float) -> None:
        """The robot is free and nothing is dominant (called every such tick)."""
        ...

    def settle(self) -> Settled | None:
        """A motivation became dominant while the robot was free: the held transition to learn now."""
        ...

    def reset(self) -> None:
        """Forget what is held (the loop stopped, or the user changed)."""
        ...


class ZeroValue:
    """``zero``: such states are worth ``no_dominant_value`` (the Q-table's ``max_value``)."""

    def defer(self, opened: OpenDecision, completed: bool, reason: str) -> bool:
        return False

    def free(self, now: float, position: UserPosition, wellbeing: float) -> None:
        return None

    def settle(self) -> Settled | None:
        return None

    def reset(self) -> None:
        return None


class LearnIdling(ZeroValue):
    """``idle``: the robot idles there (the pseudo-action ``none``), and the value of idling is
    learned like any other action, its reward the wellbeing change over the idle time."""

    def __init__(self) -> None:
        self._idle: OpenDecision | None = None

    def free(self, now: float, position: UserPosition, wellbeing: float) -> None:
        if self._idle is None:
            self._idle = OpenDecision((NO_MOTIVATION, position.value), IDLE, now, wellbeing)

    def settle(self) -> Settled | None:
        idle, self._idle = self._idle, None
        return None if idle is None else Settled(idle, True, "a motivation became dominant")

    def reset(self) -> None:
        self._idle = None


class WaitForDecision(ZeroValue):
    """``wait``: no such state in the Q-table; an action after which nothing is dominant is learned
    at the next decision, its reward the wellbeing change up to then, its next state that one's."""

    def __init__(self) -> None:
        self._held: Settled | None = None

    def defer(self, opened: OpenDecision, completed: bool, reason: str) -> bool:
        self._held = Settled(opened, completed, f"{reason}; then waited for a dominant motivation")
        return True

    def settle(self) -> Settled | None:
        held, self._held = self._held, None
        return held

    def reset(self) -> None:
        self._held = None


NO_DOMINANT_STRATEGIES: dict[str, Callable[[], NoDominantStrategy]] = {
    "idle": LearnIdling,
    "zero": ZeroValue,
    "wait": WaitForDecision,
}
"""``[dms.learning] no_dominant`` -> its strategy."""
