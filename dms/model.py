"""Drives, motivations, the dominant motivation and wellbeing (paper, section 4 and 6.1.1).

Pure and clock-free: every function takes the time it concerns, so the same code runs at 1 Hz on
the robot and 10,000 times faster in simulation, and Hypothesis can check it directly.

- A drive rises at ``rise_per_s``, saturates at its maximum, falls at ``fall_per_s`` while the
  action that lowers it runs, and after reaching 0 holds there for its satisfaction time.
- ``M = 0`` when ``D < L``, else ``M = D + w`` (Equation (1)); ``w`` is the stimulus when its
  condition holds (a user detected for Social, the robot alone for Relax).
- The dominant motivation is the highest among those whose drive is at or above its activation
  level; ties go to the one declared first; ``None`` when no drive is active.
- ``Wb = Wb_ideal - sum(D)`` (Equation (2)); as a percentage ``100 * Wb / Wb_ideal``.
"""

from __future__ import annotations

from collections.abc import Sequence

from dms.params import DriveParams


class Drive:
    """The state of one drive: its value and until when it holds at 0 after a satiation."""

    __slots__ = ("params", "value", "hold_until", "_rise", "_fall", "_max", "_sat")

    def __init__(self, params: DriveParams, start: float = 0.0) -> None:
        self.params = params
        self._rise = params.rise_per_s
        self._fall = params.fall_per_s
        self._max = params.maximum
        self._sat = params.satisfaction_s
        self.value = params.initial
        self.hold_until = start + params.satisfaction_s if (params.start_satiated and params.initial == 0) else start

    def advance(self, now: float, dt: float, lowering: bool = False) -> float:
        """Integrate the interval ``(now - dt, now]``; ``lowering``: the action that lowers it ran.

        Returns the new value.
        """
        if dt <= 0:
            return self.value
        if lowering:
            value = self.value - self._fall * dt
            if value <= 0.0:
                value = 0.0
                # Held at 0 by the action until ``now``: the satisfaction time counts from there.
                self.hold_until = now + self._sat
            self.value = value
            return value
        start = now - dt
        if self.hold_until > start:
            start = self.hold_until
        if now > start:
            value = self.value + self._rise * (now - start)
            self.value = value if value < self._max else self._max
        return self.value

    def satiate(self, now: float) -> None:
        """Set to 0 (an action satiated it); it holds there for its satisfaction time."""
        self.value = 0.0
        self.hold_until = now + self._sat

    def set(self, value: float, hold_until: float) -> None:
        """Restore a saved state."""
        if not 0.0 <= value <= self._max:
            raise ValueError(f"drive {self.params.name!r}: value {value} outside [0, {self._max}]")
        self.value = float(value)
        self.hold_until = float(hold_until)

    def __repr__(self) -> str:
        return f"Drive({self.params.name}={self.value:.2f}, hold_until={self.hold_until:.1f})"


def motivation_intensity(drive: float, activation_level: float, stimulus: float) -> float:
    """Equation (1): 0 below the activation level, else drive plus the stimulus that applies."""
    return 0.0 if drive < activation_level else drive + stimulus


def stimulus_for(params: DriveParams, user_present: bool) -> float:
    """The external stimulus ``w`` of this drive's motivation given whether a user is detected."""
    when = params.stimulus_when
    if when == "user_present":
        return params.stimulus if user_present else 0.0
    if when == "user_absent":
        return 0.0 if user_present else params.stimulus
    return 0.0


def dominant_index(drives: Sequence[float], levels: Sequence[float], motivations: Sequence[float]) -> int | None:
    """Index of the dominant motivation: the highest among the active ones (``D >= L``).

    Ties go to the lowest index (the drive declared first); ``None`` when no drive is active.
    """
    best: int | None = None
    best_m = 0.0
    for i, m in enumerate(motivations):
        if drives[i] >= levels[i] and (best is None or m > best_m):
            best = i
            best_m = m
    return best


def wellbeing(drives: Sequence[float], ideal: float) -> float:
    """Equation (2): ``Wb = Wb_ideal - sum(D)``, in drive points."""
    return ideal - sum(drives)


def wellbeing_pct(drives: Sequence[float], ideal: float) -> float:
    """Wellbeing as a percentage: 100 with every drive satiated, 0 with every drive saturated."""
    return 100.0 * (ideal - sum(drives)) / ideal
