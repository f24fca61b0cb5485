"""Tick pacing: the one place that turns "every ``tick_s``" into clock sleeps.

The loop on the robot (:meth:`dms.loop.DmsLoop.run`, :func:`dms.run.run_on_robot`), the paper's
experiment and the Gymnasium environment all tick on the grid ``start + n * period`` of their
clock, so a tick that took long (the detector waited for a camera frame) does not shift the
following ones and the trace keeps one row per period.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

from mini_hw.clock import Clock, SimulatedClock

EPSILON_S = 1e-9
"""A tick due this close to the end of the duration is not taken (float rounding of the grid)."""


def sleep_until(clock: Clock, t: float) -> None:
    """Wait on ``clock`` until time ``t`` (at once when it is past). A simulated clock jumps to
    exactly ``t``, so simulated ticks fall on the grid without rounding."""
    if isinstance(clock, SimulatedClock):
        if clock.now() < t:
            clock.set(t)
        return
    clock.sleep(max(0.0, t - clock.now()))


def tick_times(
    clock: Clock, period: float, duration_s: float | None = None, *, idle: Callable[[float], None] | None = None
) -> Iterator[float]:
    """Yield the clock time at each tick, ``period`` apart, for ``duration_s`` (None: forever).

    The first tick is now; the generator sleeps until the next grid time when it is resumed, so the
    caller's work between two ticks counts toward the period. ``idle(t)``, when given, is called
    first with the next grid time: work that fills the wait (the camera detector processing frames
    at the camera's rate); it may end a little after ``t``, and the grid is kept all the same.
    """
    if not period > 0:
        raise ValueError(f"the tick period must be > 0 s, got {period}")
    start = clock.now()
    until = None if duration_s is None else start + duration_s
    n = 0
    while until is None or clock.now() < until - EPSILON_S:
        yield clock.now()
        n += 1
        if idle is not None:
            idle(start + n * period)
        sleep_until(clock, start + n * period)
