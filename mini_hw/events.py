"""Non-blocking event queues.

Input devices (touch pads, voice activity, the tablet) push events as they happen, from whatever
thread reads the hardware; the decision loop drains them once per tick with ``poll_events()``. The
loop therefore never blocks on input, and a simulation that pushes events from the test thread is
deterministic.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Generic, TypeVar

if TYPE_CHECKING:
    from mini_hw.clock import Clock

E = TypeVar("E")


class EventQueue(Generic[E]):
    """A thread-safe FIFO that is drained, never waited on.

    ``maxlen`` bounds memory if nobody drains the queue; the oldest events are dropped first and
    counted in :attr:`dropped`, so a loss is visible rather than silent.
    """

    def __init__(self, maxlen: int = 10_000) -> None:
        self._items: deque[E] = deque()
        self._maxlen = maxlen
        self._lock = threading.Lock()
        self.dropped = 0

    def put(self, item: E) -> None:
        with self._lock:
            if len(self._items) >= self._maxlen:
                self._items.popleft()
                self.dropped += 1
            self._items.append(item)

    def drain(self) -> list[E]:
        """Every queued event, oldest first; the queue is empty afterwards."""
        with self._lock:
            items = list(self._items)
            self._items.clear()
            return items

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)


@dataclass(frozen=True)
class FaultEvent:
    """A device became unhealthy (or recovered) outside of any call, e.g. in a reader thread.

    ``error`` is the exception that describes the fault; ``recovered`` is True for the event that
    says the device works again.
    """

    device: str
    timestamp: float
    error: Exception | None
    recovered: bool = False

    def __str__(self) -> str:
        if self.recovered:
            return f"{self.device}: recovered at t={self.timestamp:.3f}"
        return f"{self.device}: fault at t={self.timestamp:.3f}: {self.error}"


def wait_for_event(
    clock: Clock, poll: Callable[[], list[E]], match: Callable[[E], bool], until: float | None, poll_s: float
) -> E | None:
    """Poll ``poll()`` every ``poll_s`` of ``clock`` time until an event ``match``es; return it, or
    None once the clock reaches ``until`` (``None``: never). Events polled on the way are consumed.

    The gpiozero-style waits of the input devices (``wait_for_touch``, ``wait_for_speech``) are
    this loop; on a :class:`~mini_hw.clock.SimulatedClock` it advances time instead of waiting.
    """
    while True:
        for event in poll():
            if match(event):
                return event
        if until is not None and clock.now() >= until:
            return None
        clock.sleep(poll_s)
