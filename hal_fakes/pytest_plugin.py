"""pytest fixtures for testing code that uses mini-hw (registered through the ``pytest11`` entry
point, so installing the package is enough).

- ``sim_clock``: a fresh :class:`~mini_hw.clock.SimulatedClock` at t = 0.
- ``fake_robot``: an opened :class:`~hal_fakes.robot.FakeRobot` on ``sim_clock``, closed after
  the test. Annotate the parameter as ``fake_robot: FakeRobot`` and a type checker sees the fakes'
  own methods (``fake_robot.touch.tap("head")``, ``fake_robot.speaker.said``...).

Faults a test injected are cleared before the robot closes: the test has already seen them, and
closing (rest pose, torque off) must not turn them into an error of the fixture's teardown.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from hal_fakes.robot import FakeRobot
from hal_fakes.robot import fake_robot as make_fake_robot
from mini_hw.clock import SimulatedClock


@pytest.fixture
def sim_clock() -> SimulatedClock:
    return SimulatedClock()


@pytest.fixture
def fake_robot(sim_clock: SimulatedClock) -> Iterator[FakeRobot]:
    robot = make_fake_robot(sim_clock)
    robot.open()
    try:
        yield robot
    finally:
        robot.clear_faults()
        robot.close()
