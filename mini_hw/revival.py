"""Devices that failed to open at start, retried in the background until they open.

A robot must start with an eye unplugged or the body board off: :class:`DeviceReviver` keeps the
devices that failed to open, tries each again after a back-off that doubles from
``first_retry_s`` up to ``max_retry_s`` (times on the robot's injected clock), and when one opens,
reports it as recovered. Opening can block (a board waits for its first heartbeat), so retries run
in a thread; it waits in short real-time slices and compares due times with the injected clock,
so it never moves a :class:`~mini_hw.clock.SimulatedClock` (tests advance it and call
:meth:`DeviceReviver.retry_due` or wait for the thread).
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

from mini_hw.clock import Clock
from mini_hw.device import Device
from mini_hw.errors import HalError
from mini_hw.events import EventQueue, FaultEvent
from mini_hw.resources import Resource

log = logging.getLogger(__name__)

POLL_S = 0.05
"""Real-time slice of the reviver thread's wait (how soon it sees a due retry or a stop)."""


@dataclass
class Unavailable:
    """A device that is not open, why, and when it is tried next."""

    device: Device
    error: HalError
    since: float
    next_try: float
    backoff_s: float
    attempts: int = 0
    needs: Resource | None = None
    """The shared resource (a body board) the device needs open first."""


class DeviceReviver:
    """Retries opening devices with exponential back-off; reports each fault and recovery once."""

    def __init__(self, clock: Clock, *, first_retry_s: float = 0.5, max_retry_s: float = 10.0) -> None:
        if not 0 < first_retry_s <= max_retry_s:
            raise ValueError(f"need 0 < first_retry_s <= max_retry_s, got {first_retry_s}, {max_retry_s}")
        self.clock = clock
        self.first_retry_s = first_retry_s
        self.max_retry_s = max_retry_s
        self.events: EventQueue[FaultEvent] = EventQueue()
        self._pending: dict[str, Unavailable] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.background = True
        """When False, :meth:`start` starts no thread: the owner calls :meth:`retry_due` (tests)."""

    def add(self, kind: str, device: Device, error: HalError, *, needs: Resource | None = None) -> None:
        """``device`` (slot ``kind``) failed to open with ``error``: report it and retry later
        (opening ``needs`` first, when it is a resource that is not open)."""
        now = self.clock.now()
        with self._lock:
            self._pending[kind] = Unavailable(device, error, now, now + self.first_retry_s, self.first_retry_s,
                                              needs=needs)  # fmt: skip
        log.warning("%s unavailable, the robot starts without it (retrying in the background): %s", kind, error)
        self.events.put(FaultEvent(kind, now, error, False))

    def unavailable(self) -> dict[str, Unavailable]:
        with self._lock:
            return dict(self._pending)

    def retry_due(self) -> list[str]:
        """Try every device whose retry is due; returns the slots that opened."""
        opened: list[str] = []
        for kind, entry in self.unavailable().items():
            if self._stop.is_set() or self.clock.now() < entry.next_try:
                continue
            entry.attempts += 1
            try:
                if entry.needs is not None and not entry.needs.is_open:
                    entry.needs.open()
                entry.device.open()
            except HalError as exc:
                entry.error = exc
                entry.backoff_s = min(self.max_retry_s, entry.backoff_s * 2)
                entry.next_try = self.clock.now() + entry.backoff_s
                log.debug("%s still unavailable (attempt %d): %s", kind, entry.attempts, exc)
                continue
            now = self.clock.now()
            with self._lock:
                self._pending.pop(kind, None)
            log.warning("%s available again after %.1f s (%d attempts)", kind, now - entry.since, entry.attempts)
            self.events.put(FaultEvent(kind, now, None, True))
            opened.append(kind)
        return opened

    def start(self) -> None:
        if self._thread is None and self._pending and self.background:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="device-reviver", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(POLL_S):
            self.retry_due()
            with self._lock:
                if not self._pending:
                    return

    def stop(self) -> None:
        """Stop retrying (before the robot closes); waits for an open in progress to finish."""
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(2.0)  # an open in progress may block longer: it is a daemon thread
        with self._lock:
            self._pending.clear()
