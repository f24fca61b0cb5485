"""Where the user is, as the decision-making system sees it (paper, section 6.1.2).

Perception reports a raw :class:`Detection` each tick (nobody, a face far away, a body near);
:class:`PositionTracker` turns it into one of the five external states. Passing between far and
near goes through a transition state (``sitting`` or ``standing_up``) that is confirmed, or undone,
after a confirmation delay (10 s in the paper) according to what is detected then.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol, runtime_checkable


class Detection(enum.StrEnum):
    """What the user detector sees at one instant (section 5.3)."""

    NONE = "none"
    FAR = "far"
    NEAR = "near"


class UserPosition(enum.StrEnum):
    """The robot's external state: the user's position (section 6.1.2)."""

    ABSENT = "absent"
    FAR = "far"
    SITTING = "sitting"
    NEAR = "near"
    STANDING_UP = "standing_up"


_STEADY = {Detection.NONE: UserPosition.ABSENT, Detection.FAR: UserPosition.FAR, Detection.NEAR: UserPosition.NEAR}


@runtime_checkable
class UserPositionSource(Protocol):
    """Anything that tells the decision loop where the user is: the camera-based detector on the
    robot, or the simulated user of the fake world."""

    def read_position(self, now: float) -> UserPosition:
        """The user's position at clock time ``now``; called once per loop tick."""
        ...


@dataclass
class PositionTracker:
    """Raw detections in, the five-state user position out.

    A change into ``near`` from ``far`` or ``absent`` becomes ``sitting``; a change out of ``near``
    becomes ``standing_up``. A transition state lasts ``confirm_s`` seconds, then resolves to
    whatever is detected at that moment (so a user who sat down stays ``near``, one who only leant
    in goes back to ``far``). Changes between ``far`` and ``absent`` are immediate.
    """

    confirm_s: float = 10.0
    position: UserPosition = UserPosition.ABSENT
    _transition_since: float | None = None

    def __post_init__(self) -> None:
        if self.confirm_s < 0:
            raise ValueError(f"confirm_s must be >= 0, got {self.confirm_s}")

    def update(self, detection: Detection, now: float) -> UserPosition:
        """Feed the detection at clock time ``now``; returns the tracked position."""
        detection = Detection(detection)
        if self.position in (UserPosition.SITTING, UserPosition.STANDING_UP):
            assert self._transition_since is not None
            if now - self._transition_since < self.confirm_s:
                return self.position
            self._transition_since = None
            self.position = _STEADY[detection]
            return self.position
        was_near = self.position is UserPosition.NEAR
        is_near = detection is Detection.NEAR
        if was_near != is_near:
            self.position = UserPosition.STANDING_UP if was_near else UserPosition.SITTING
            self._transition_since = now
        else:
            self.position = _STEADY[detection]
        return self.position

    def reset(self) -> None:
        self.position = UserPosition.ABSENT
        self._transition_since = None
