"""Capacitive touch pads on Mini's body."""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from mini_hw import telemetry
from mini_hw.clock import deadline
from mini_hw.device import Device
from mini_hw.devices.checks import check_choice, check_number, check_optional_timeout
from mini_hw.events import wait_for_event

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


TouchCallback = Callable[[TouchEvent], None]


class TouchSensors(Device):
    """A set of named touch pads.

    Besides :meth:`poll_events`, gpiozero-style helpers: :meth:`wait_for_touch` blocks (on the
    injected clock) until a pad is touched, and :attr:`when_touched` / :attr:`when_released` are
    called with each event as it is polled (in the thread that polls, e.g. the decision loop).
    """

    kind = "touch"
    Params: ClassVar[type[Any]] = TouchParams
    when_touched: TouchCallback | None = None
    """Called with every touch event :meth:`poll_events` returns."""
    when_released: TouchCallback | None = None
    """Called with every release event :meth:`poll_events` returns."""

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
        if events and (self.when_touched is not None or self.when_released is not None):
            for e in events:
                callback = self.when_touched if e.touched else self.when_released
                if callback is not None:
                    callback(e)
        return events

    def wait_for_touch(self, timeout: float | None = None, pad: str | None = None,
                       poll_s: float = 0.02) -> TouchEvent | None:  # fmt: skip
        """Wait until a touch begins (on ``pad``, or on any pad); returns its event, or None when
        ``timeout`` seconds passed first (``None``: wait forever). The events polled while waiting
        are consumed, as by :meth:`poll_events`."""
        if pad is not None:
            pad = check_choice(self.name, "pad", pad, self.pads)
        timeout = check_optional_timeout(self.name, "timeout", timeout)
        poll_s = check_number(self.name, "poll_s", poll_s, 0.0, low_open=True)
        self._require_open()
        return wait_for_event(self.clock, self.poll_events, lambda e: e.touched and pad in (None, e.pad),
                              deadline(self.clock, timeout), poll_s)  # fmt: skip

    @abc.abstractmethod
    def _state(self) -> dict[str, bool]: ...

    @abc.abstractmethod
    def _poll_events(self) -> list[TouchEvent]: ...
