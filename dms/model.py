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

:class:`Homeostasis` is all of it for one robot, what the decision loop runs each tick; the
functions below it state the equations one at a time, the oracle the property tests check the
loop's ticks against (:mod:`dms.testing`, :mod:`dms.simulation.testing`).
"""

from __future__ import annotations

from collections.abc import Sequence

from dms.params import DmsParams, DriveParams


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


class Homeostasis:
    """The robot's drives together: their course over time (lowered while the action that lowers
    one runs), the motivations and the dominant one (Equation (1)), satiation by a completed
    action, and wellbeing (Equation (2)). The per-drive parameters are read once into tuples: this
    runs at every tick of every simulated run."""

    def __init__(self, params: DmsParams, start: float) -> None:
        self.drives = [Drive(d, start) for d in params.drives]
        self.drive_names = tuple(d.name for d in params.drives)
        self.motivation_names = params.motivations
        self.ideal = params.wellbeing_ideal
        """``Wb_ideal``: the sum of the drives' maxima."""
        self._levels = tuple(d.activation_level for d in params.drives)
        self._stimuli = tuple(d.stimulus for d in params.drives)
        self._when = tuple(d.stimulus_when for d in params.drives)
        self._lowered_by = tuple(params.lowered_by(i) for i in range(len(params.drives)))
        self._satiated_by = tuple(params.satiated_by(i) for i in range(len(params.drives)))

    def advance(self, now: float, dt: float, lowering: str | None) -> list[float]:
        """Every drive over ``(now - dt, now]``, with ``lowering`` the running action that lowers
        drives (None: none runs); the new values."""
        return [drive.advance(now, dt, lowering is not None and lowering in lowered_by)
                for drive, lowered_by in zip(self.drives, self._lowered_by, strict=True)]  # fmt: skip

    def rested(self, action: str, values: Sequence[float]) -> bool:
        """Whether every drive ``action`` lowers is at 0 (the end of a Sleep)."""
        return all(v == 0.0 for v, lb in zip(values, self._lowered_by, strict=True) if action in lb)

    def motivate(self, values: Sequence[float], user_present: bool) -> tuple[tuple[float, ...], str | None]:
        """The motivations of the drives at ``values`` (Equation (1)) and the dominant one's name:
        the highest active, the first declared on a tie, None when no drive is active."""
        motivations = []
        best = -1
        best_m = 0.0
        for i, value in enumerate(values):
            if value < self._levels[i]:
                motivations.append(0.0)
                continue
            when = self._when[i]
            if (when == "user_present" and user_present) or (when == "user_absent" and not user_present):
                m = value + self._stimuli[i]
            else:
                m = value
            motivations.append(m)
            if best < 0 or m > best_m:
                best, best_m = i, m
        return tuple(motivations), (self.motivation_names[best] if best >= 0 else None)

    def satiate(self, action: str, now: float, values: list[float]) -> None:
        """A completed ``action`` satiates the drives it resets (their ``values`` set to 0 too)."""
        for i, satiated_by in enumerate(self._satiated_by):
            if action in satiated_by:
                self.drives[i].satiate(now)
                values[i] = 0.0

    def wellbeing(self, values: Sequence[float]) -> float:
        """Equation (2) at ``values``, in drive points."""
        return wellbeing(values, self.ideal)

    def wellbeing_pct(self, values: Sequence[float]) -> float:
        """Wellbeing at ``values``, as a percentage of ``Wb_ideal``."""
        return wellbeing_pct(values, self.ideal)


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
