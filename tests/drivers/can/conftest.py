"""Fixtures for the body-board tests: an emulated board on a fresh python-can virtual channel."""

from __future__ import annotations

import threading
import uuid
from collections.abc import Callable, Iterator

import pytest

from drivers.bodyboard.leds import CanLedParams, CanLeds
from drivers.bodyboard.link import BodyBoardLink, open_links
from drivers.bodyboard.touch import CanTouchParams, CanTouchSensors
from hal_fakes.emulators.bodyboard import BodyBoardEmulator
from mini_hw.clock import SimulatedClock


def wait_until(predicate: Callable[[], bool], timeout: float = 3.0, what: str = "condition") -> None:
    """Wait for another thread to catch up (a synchronisation, not a timing assertion)."""
    pause = threading.Event()
    deadline_polls = int(timeout / 0.002)
    for _ in range(deadline_polls):
        if predicate():
            return
        pause.wait(0.002)
    raise AssertionError(f"timed out waiting for {what}")


def settle(link: BodyBoardLink | None, emu: BodyBoardEmulator) -> None:
    """Wait until the driver's reader has processed every frame the emulator sent so far.

    The emulator sends a heartbeat now; frames arrive in order, so when the reader has seen that
    heartbeat's counter it has seen everything before it.
    """
    assert link is not None
    counter = emu.heartbeat_now()

    def caught_up() -> bool:
        last = link.last_heartbeat_counter
        return last is not None and (last - counter) % 256 < 128  # that heartbeat or a later one

    wait_until(caught_up, what="the reader to drain the bus")


@pytest.fixture
def channel() -> str:
    return f"bodyboard-test-{uuid.uuid4().hex[:8]}"


@pytest.fixture
def clock() -> SimulatedClock:
    return SimulatedClock()


@pytest.fixture
def emulator(channel: str, clock: SimulatedClock) -> Iterator[BodyBoardEmulator]:
    emu = BodyBoardEmulator(channel, clock=clock)
    emu.start()
    try:
        yield emu
    finally:
        emu.stop()
        assert emu.error is None, f"the emulator thread failed: {emu.error!r}"


@pytest.fixture(autouse=True)
def no_leaked_links() -> Iterator[None]:
    yield
    assert open_links() == [], "a test left a body-board link open"


@pytest.fixture
def touch(channel: str, clock: SimulatedClock, emulator: BodyBoardEmulator) -> Iterator[CanTouchSensors]:
    dev = CanTouchSensors(CanTouchParams(interface="virtual", channel=channel), clock=clock)
    dev.open()
    try:
        yield dev
    finally:
        dev.close()


@pytest.fixture
def leds(channel: str, clock: SimulatedClock, emulator: BodyBoardEmulator) -> Iterator[CanLeds]:
    dev = CanLeds(CanLedParams(interface="virtual", channel=channel), clock=clock)
    dev.open()
    try:
        yield dev
    finally:
        dev.close()
