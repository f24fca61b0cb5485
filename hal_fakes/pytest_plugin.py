"""pytest fixtures for testing code that uses mini-hw (registered through the ``pytest11`` entry
point, so installing the package is enough).

- ``sim_clock``: a fresh :class:`~mini_hw.clock.SimulatedClock` at t = 0.
- ``fake_robot``: an opened all-fake :class:`~mini_hw.robot.Robot` on ``sim_clock``, closed after
  the test.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from mini_hw.clock import SimulatedClock
from mini_hw.robot import Robot


@pytest.fixture
def sim_clock() -> SimulatedClock:
    return SimulatedClock()


@pytest.fixture
def fake_robot(sim_clock: SimulatedClock) -> Iterator[Robot]:
    from hal_fakes.robot import fake_robot as make_fake_robot

    robot = make_fake_robot(sim_clock)
    robot.open()
    try:
        yield robot
    finally:
        robot.close()
