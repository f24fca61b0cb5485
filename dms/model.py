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

    __slots__ = ("params", "value", "hold_until", "_rise", "_fall", "_max", "_sat", "_anchor", "_falling", "_last_t")

    def __init__(self, params: DriveParams, start: float = 0.0) -> None:
        self.params = params
        self._rise = params.rise_per_s
        self._fall = params.fall_per_s
        self._max = params.maximum
        self._sat = params.satisfaction_s
        self.value = params.initial
        self.hold_until = start + params.satisfaction_s if (params.start_satiated and params.initial == 0) else start
        # The value and time at which the current uninterrupted rise (or fall) began: values are
        # computed from there (``v0 + rate * elapsed``), not by adding ``rate * dt`` every tick,
        # so 100 ticks of 0.2 give exactly 20.0 and a level is reached on the tick it should be.
        self._anchor: tuple[float, float] | None = (self.value, start)
        self._falling = False
        self._last_t = start

    def advance(self, now: float, dt: float, lowering: bool = False) -> float:
        """Integrate the interval ``(now - dt, now]``; ``lowering``: the action that lowers it ran.

        Returns the new value.
        """
        if dt <= 0:
            return self.value
        begin = now - dt
        anchor = self._anchor
        if anchor is None or lowering != self._falling or abs(begin - self._last_t) > 1e-9:
            # A new stretch (the action started or stopped, a restored state, or a gap).
            anchor = self._anchor = (self.value, begin)
            self._falling = lowering
        self._last_t = now
        v0, t0 = anchor
        if lowering:
            value = v0 - self._fall * (now - t0)
            if value <= 0.0:
                value = 0.0
                # Held at 0 by the action until ``now``: the satisfaction time counts from there.
                self.hold_until = now + self._sat
            self.value = value
            return value
        start = t0 if t0 > self.hold_until else self.hold_until
        if now > start:
            value = v0 + self._rise * (now - start)
            self.value = value if value < self._max else self._max
        return self.value

    def satiate(self, now: float) -> None:
        """Set to 0 (an action satiated it); it holds there for its satisfaction time."""
        self.value = 0.0
        self.hold_until = now + self._sat
        self._anchor = (0.0, now)
        self._falling = False
        self._last_t = now

    def set(self, value: float, hold_until: float) -> None:
        """Restore a saved state."""
        if not 0.0 <= value <= self._max:
            raise ValueError(f"drive {self.params.name!r}: value {value} outside [0, {self._max}]")
        self.value = float(value)
        self.hold_until = float(hold_until)
        self._anchor = None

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
