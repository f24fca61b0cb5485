"""The one tick pacer (dms.pacing) and the loop's pluggable decider."""

from __future__ import annotations

import pytest

from dms.decisions import Decider
from dms.learning import Learner
from dms.pacing import tick_times
from mini_hw.clock import SimulatedClock


def test_ticks_fall_on_the_grid_even_when_one_overran() -> None:
    clock = SimulatedClock(10.0)
    seen = []
    for now in tick_times(clock, 0.5, 3.0):
        seen.append(now)
        if len(seen) == 2:
            clock.advance(0.7)  # this tick took longer than the period: the next one is late...
    assert seen == pytest.approx([10.0, 10.5, 11.2, 11.5, 12.0, 12.5])  # ...then back on the grid
    assert seen[3:] == [11.5, 12.0, 12.5]  # exactly: a simulated clock jumps to the grid time


def test_forever_until_the_caller_stops_and_bad_periods() -> None:
    clock = SimulatedClock()
    ticks = tick_times(clock, 1.0)
    assert [next(ticks) for _ in range(4)] == [0.0, 1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match="period"):
        next(tick_times(clock, 0.0))


def test_a_decider_chooses_every_action(fake_robot, sim_clock) -> None:  # type: ignore[no-untyped-def]
    from dms.loop import DmsLoop
    from dms.params import DmsParams
    from hal_fakes.world.scene import SceneState, StaticScene

    class AlwaysSleep:
        def choose(self, state: tuple[str, str], learner: Learner, temperature: float) -> str | None:
            return "sleep"

    decider: Decider = AlwaysSleep()
    from dms.simulation.sources import OracleSource

    loop = DmsLoop(fake_robot, OracleSource(StaticScene(SceneState.far())), DmsParams(), decider=decider)
    started = set()
    for _ in range(600):
        loop.tick()
        if loop.behaviour is not None:
            started.add(loop.behaviour.action)
        sim_clock.advance(1.0)
    assert started == {"sleep"}
