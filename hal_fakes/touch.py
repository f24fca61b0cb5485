"""Fake touch pads: the test (or the simulated user) touches and releases them."""

from __future__ import annotations

from dataclasses import dataclass

from hal_fakes.base import FakeDevice
from hal_fakes.faults import FakeParams
from mini_hw.devices.checks import check_choice
from mini_hw.devices.touch import TouchEvent, TouchParams, TouchSensors
from mini_hw.events import EventQueue


@dataclass(frozen=True)
class FakeTouchParams(TouchParams, FakeParams):
    """Pad names and the starting fault state."""


class FakeTouchSensors(FakeDevice, TouchSensors):
    Params = FakeTouchParams

    def _open(self) -> None:
        super()._open()
        self._touched = dict.fromkeys(self.pads, False)
        self._events: EventQueue[TouchEvent] = EventQueue()

    # -- what the world does ---------------------------------------------------------------
    def touch(self, pad: str) -> None:
        """A touch begins on ``pad`` now (no event if already touched, or while frozen)."""
        self._set(pad, True)

    def release(self, pad: str) -> None:
        """The touch on ``pad`` ends now."""
        self._set(pad, False)

    def tap(self, pad: str) -> None:
        """A touch and its release at the same instant."""
        self.touch(pad)
        self.release(pad)

    def _set(self, pad: str, touched: bool) -> None:
        self._require_open()
        pad = check_choice(self.name, "pad", pad, self.pads)
        if self.frozen or self._touched[pad] == touched:
            return
        self._touched[pad] = touched
        self._events.put(TouchEvent(pad, touched, self.clock.now()))

    # -- the interface ---------------------------------------------------------------------
    def _state(self) -> dict[str, bool]:
        self._check_fault("state")
        return dict(self._touched)

    def _poll_events(self) -> list[TouchEvent]:
        self._check_fault("poll_events")
        return self._events.drain()
