"""Fixtures for the body-board tests: an emulated board on a fresh python-can virtual channel."""

from __future__ import annotations

import threading
import uuid
from collections.abc import Callable, Iterator

import pytest

from drivers.bodyboard.leds import CanLeds
from drivers.bodyboard.link import BodyBoardLink
from drivers.bodyboard.params import BodyBoardParams
from drivers.bodyboard.touch import CanTouchSensors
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


def board_link(channel: str, clock: SimulatedClock, **params: object) -> BodyBoardLink:
    """A (closed) link to the board on the virtual ``channel``."""
    return BodyBoardLink(BodyBoardParams(interface="virtual", channel=channel, **params), clock=clock)  # type: ignore[arg-type]


@pytest.fixture
def link(channel: str, clock: SimulatedClock, emulator: BodyBoardEmulator) -> Iterator[BodyBoardLink]:
    """The board's link, opened, as a robot opens it before its devices."""
    shared = board_link(channel, clock)
    shared.open()
    try:
        yield shared
        assert shared.attached == (), "a test left a device attached to the body-board link"
    finally:
        shared.close()


@pytest.fixture
def touch(link: BodyBoardLink) -> Iterator[CanTouchSensors]:
    dev = CanTouchSensors(resource=link)
    dev.open()
    try:
        yield dev
    finally:
        dev.close()


@pytest.fixture
def leds(link: BodyBoardLink) -> Iterator[CanLeds]:
    dev = CanLeds(resource=link)
    dev.open()
    try:
        yield dev
    finally:
        dev.close()
