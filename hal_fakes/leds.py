"""Fake body LEDs: remembers what it was told (see :meth:`Leds.state`) and logs each command."""

from __future__ import annotations

from hal_fakes.base import FakeDevice
from hal_fakes.faults import FakeParams
from mini_hw.devices.leds import RGB, CheekSide, Leds


class FakeLeds(FakeDevice, Leds):
    Params = FakeParams

    def _set_heart(self, color: RGB, bpm: float) -> None:
        self._record("set_heart", color=color, bpm=bpm)

    def _set_cheek(self, side: CheekSide, color: RGB) -> None:
        self._record("set_cheek", side=side, color=color)

    def _set_mouth(self, level: int, color: RGB) -> None:
        self._record("set_mouth", level=level, color=color)

    def _set_brightness(self, brightness: float) -> None:
        self._record("set_brightness", brightness=brightness)
