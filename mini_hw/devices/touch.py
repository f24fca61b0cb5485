"""Capacitive touch pads on Mini's body."""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, ClassVar

from mini_hw import telemetry
from mini_hw.device import Device

DEFAULT_PADS: tuple[str, ...] = ("head", "belly", "left_arm", "right_arm")


@dataclass(frozen=True)
class TouchParams:
    """Parameters every touch driver accepts."""

    pads: tuple[str, ...] = DEFAULT_PADS
    """The names of the pads, in the order the hardware numbers them."""

    def __post_init__(self) -> None:
        if not self.pads:
            raise ValueError("at least one pad must be named")
        if len(set(self.pads)) != len(self.pads):
            raise ValueError(f"pad names must be unique, got {list(self.pads)}")


@dataclass(frozen=True)
class TouchEvent:
    """A pad changed: ``touched`` is True when a touch began, False when it was released.

    ``timestamp`` is the clock time the change happened (seconds).
    """

    pad: str
    touched: bool
    timestamp: float


class TouchSensors(Device):
    """A set of named touch pads."""

    kind = "touch"
    Params: ClassVar[type[Any]] = TouchParams

    @property
    def pads(self) -> tuple[str, ...]:
        """The names of every pad."""
        return tuple(self.params.pads)

    def state(self) -> dict[str, bool]:
        """Whether each pad is touched now."""
        self._require_open()
        return self._state()

    def poll_events(self) -> list[TouchEvent]:
        """Touch and release events since the last poll, oldest first. Never blocks."""
        self._require_open()
        events = self._poll_events()
        if events and telemetry.TOUCH.subscribed:
            now = self.clock.now()
            for e in events:
                telemetry.TOUCH.publish(now, {"pad": e.pad, "touched": e.touched, "timestamp": e.timestamp})
        return events

    @abc.abstractmethod
    def _state(self) -> dict[str, bool]: ...

    @abc.abstractmethod
    def _poll_events(self) -> list[TouchEvent]: ...
