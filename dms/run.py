"""Run the decision-making system on a robot (real drivers from a config, or the fakes).

:func:`run_on_robot` is what ``mini dms run`` does: it loads the learning of the stored users,
ticks a :class:`~dms.loop.DmsLoop` at ``tick_s`` on the robot's clock for ``duration_s`` (or until
interrupted) — between ticks the camera detector processes every frame the camera gives —, saves
the learning every ``save_every_s`` and when it stops — also on Ctrl-C or an
error — and leaves the robot in its neutral look.
"""

from __future__ import annotations

import random
from collections.abc import Callable

from dms.loop import DmsLoop, Tick
from dms.pacing import tick_times
from dms.params import DmsParams
from dms.policy import DEFAULT_USER, PolicyBook
from dms.store import PolicyStore
from dms.user_position import UserPositionSource
from mini_hw.robot import Robot


def run_on_robot(
    robot: Robot,
    source: UserPositionSource,
    params: DmsParams | None = None,
    *,
    store: PolicyStore | None = None,
    user_id: str = DEFAULT_USER,
    duration_s: float | None = None,
    save_every_s: float = 60.0,
    rng: random.Random | None = None,
    on_tick: Callable[[Tick], None] | None = None,
    on_start: Callable[[DmsLoop], None] | None = None,
) -> DmsLoop:
    """Run until ``duration_s`` of clock time passed (None: until interrupted); returns the loop.

    ``on_start`` sees the loop before its first tick (where a recording captures its settings)."""
    params = params if params is not None else DmsParams()
    if duration_s is not None and duration_s < 0:
        raise ValueError(f"duration must be >= 0 s, got {duration_s}")
    if not save_every_s > 0:
        raise ValueError(f"save_every_s must be > 0, got {save_every_s}")
    book = PolicyBook(params)
    if store is not None:
        store.load(book)
    loop = DmsLoop(robot, source, params, policies=book, user_id=user_id, rng=rng)
    if on_start is not None:
        on_start(loop)
    clock = robot.clock
    next_save = clock.now() + save_every_s
    # A source that works between ticks (the camera detector's ``run_until``) processes frames at
    # the camera's rate while the loop waits, instead of one frame per tick.
    run_until = getattr(source, "run_until", None)
    try:
        for _ in tick_times(clock, params.tick_s, duration_s, idle=run_until if callable(run_until) else None):
            record = loop.tick()
            if on_tick is not None:
                on_tick(record)
            now = clock.now()
            if store is not None and now >= next_save:
                store.save(book)
                next_save = now + save_every_s
    finally:
        loop.sync()
        loop.stop()
        if store is not None:
            store.save(book)
    return loop
