"""The body-board drivers pass the HAL contract suite on the emulated board."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from typing import Any

import pytest

from drivers.bodyboard.leds import CanLeds
from drivers.bodyboard.link import BodyBoardLink
from drivers.bodyboard.touch import CanTouchSensors
from hal_fakes.emulators.bodyboard import BodyBoardEmulator
from mini_hw.clock import SimulatedClock
from mini_hw.testing.contract import LedsContract, TouchContract
from tests.drivers.can.conftest import board_link, settle


class _OnEmulator:
    clock: SimulatedClock
    emu: BodyBoardEmulator
    link: BodyBoardLink

    @pytest.fixture(autouse=True)
    def _board(self) -> Iterator[None]:
        channel = f"contract-{uuid.uuid4().hex[:8]}"
        self.clock = SimulatedClock()
        self.emu = BodyBoardEmulator(channel, clock=self.clock).start()
        self.link = board_link(channel, self.clock)
        try:
            with self.link:  # the board is opened by its owner, before the device under test
                yield
        finally:
            self.emu.stop()


class TestCanTouchContract(_OnEmulator, TouchContract):
    def make_device(self) -> CanTouchSensors:
        return CanTouchSensors(resource=self.link)

    def press(self, device: Any, pad: str) -> None:
        self.emu.touch(device.pads.index(pad))

    def release(self, device: Any, pad: str) -> None:
        self.emu.release(device.pads.index(pad))

    def wait_for_events(self, device: Any) -> None:
        settle(device.link, self.emu)
        self.advance(device, 0.1)


class TestCanLedsContract(_OnEmulator, LedsContract):
    def make_device(self) -> CanLeds:
        return CanLeds(resource=self.link)
