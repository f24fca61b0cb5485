"""Parameters of the face vote and the tablet's question: ``[perception.identity.vote]`` and
``[perception.identity.ask]`` of the robot's config (:mod:`dms.perception.vote`,
:mod:`dms.user_switch`). Every number declares its range once, here; ``docs/config.md`` lists them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from mini_hw.params import Between, FieldError, check_ranges


@dataclass(frozen=True)
class VoteParams:
    """How faces are voted on and carried (the numbers are ours: the paper identifies nobody)."""

    identify_every_s: Annotated[float, Between(0, 3600)] = 0.3
    """While the person is not identified yet, a face is identified at most this often."""
    recheck_every_s: Annotated[float, Between(0, 3600)] = 15.0
    """Once identified, a visible face is identified again this often (a changed person is seen)."""
    cpu_budget: Annotated[float, Between(0, 1, open_lo=True)] = 0.10
    """Identification's share of one core, at most: after a look that took C seconds of CPU (its
    own thread's time, measured around the embedder and the lookup), the next look waits at least
    C / cpu_budget seconds, whatever ``identify_every_s`` says (0.1 s of CPU -> 1 s). So the budget
    holds on any machine: a slower one looks less often."""
    window: Annotated[int, Between(1, 100)] = 5
    """The last N guesses vote."""
    min_votes: Annotated[int, Between(1, 100)] = 3
    """A name (or "unknown") needs this many of the window's guesses, and more than any other."""
    guest_after_s: Annotated[float, Between(0, 86400)] = 10.0
    """A person whose face the window votes unknown, in front for this long since the first
    unknown guess (seen or carried by the position track), becomes a new guest."""
    forget_after_s: Annotated[float, Between(0, 86400)] = 10.0
    """Nobody in front for this long ends the person: the next face is identified afresh."""
    guest_embeddings: Annotated[int, Between(1, 1000)] = 5
    """How many of an unknown face's embeddings are enrolled for a new guest (or a confirmed user)."""

    def __post_init__(self) -> None:
        check_ranges(self)  # the ranges declared above are the only ones
        if self.min_votes > self.window:
            raise FieldError("min_votes", f"must be <= window ({self.window}), got {self.min_votes}")


@dataclass(frozen=True)
class AskParams:
    """When the tablet asks who is there (our numbers: the paper identifies nobody)."""

    ask: bool = True
    """Ask on the tablet when the camera cannot tell (False: never ask)."""
    answer_timeout_s: Annotated[float, Between(0, 3600, open_lo=True)] = 20.0
    """A question nobody answers in this time is given up (for that person)."""
    confirm_below: Annotated[float, Between(0, 10)] = 0.75
    """"Are you NAME?" when the nearest enrolled face was within this distance (else "Who are you?")."""

    def __post_init__(self) -> None:
        check_ranges(self)  # the ranges declared above are the only ones
