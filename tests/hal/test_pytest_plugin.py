"""The pytest plugin that ships with the package: its fixtures work in a user's own test suite."""

from __future__ import annotations

import pytest

from mini_hw import Robot, SimulatedClock

pytest_plugins = ["pytester"]


def test_fixtures_are_available_here(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    assert fake_robot.is_open and fake_robot.clock is sim_clock
    fake_robot.servos.move({"head_tilt": 10.0}, speed_dps=10.0)
    sim_clock.advance(0.5)
    assert fake_robot.servos.positions()["head_tilt"] == pytest.approx(5.0)


def test_a_user_project_gets_the_fixtures_from_the_installed_plugin(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(
        """
        def test_user(fake_robot, sim_clock):
            fake_robot.touch.touch("head")
            sim_clock.advance(1.0)
            events = fake_robot.touch.poll_events()
            assert [(e.pad, e.touched, e.timestamp) for e in events] == [("head", True, 0.0)]
        """
    )
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)
