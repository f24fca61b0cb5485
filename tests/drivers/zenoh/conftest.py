"""Fixtures: a robot of fakes served by another process on a free loopback port, per test module."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.drivers.zenoh.served import ServedRobot, free_port


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest) -> Iterator[ServedRobot]:
    robot = ServedRobot(robot=f"test-{Path(str(request.path)).stem.replace('_', '-')}", port=free_port())
    robot.start(tmp_path_factory.mktemp("zenoh"))
    try:
        yield robot
    finally:
        robot.close()
