"""One transport's fault state: report a failure once, report the recovery, pace reconnections.

A driver whose port can fail (the Dynamixel bus, each eye's display) must not queue a fault event
on every failed call, must say when the transport works again, and must not hammer a pulled cable
with reopen attempts. :class:`LinkFaults` holds that logic once, on the device's injected clock.
"""

from __future__ import annotations

from collections.abc import Callable

from mini_hw.clock import Clock
from mini_hw.errors import DeviceDisconnectedError, HalError

Report = Callable[..., None]
"""``report(error, recovered=...)``: the device's fault queue (``Device._report_fault``)."""


class LinkFaults:
    """Whether one transport fails now, and when it may next be reopened."""

    def __init__(self, device: str, clock: Clock, report: Report, *, reconnect_interval_s: float) -> None:
        self.device = device
        self.clock = clock
        self._report = report
        self.reconnect_interval_s = reconnect_interval_s
        self.problem: str | None = None
        """The current failure's message (None while the transport works)."""
        self.last_attempt = float("-inf")
        """Clock time of the last reconnection attempt (or of the disconnection)."""

    def fault(self, error: HalError, *, again: bool = False) -> None:
        """One fault event when the transport goes from working to failing (not one per failed
        call); ``again`` reports even if it was already failing (a new, different problem)."""
        if self.problem is None or again:
            self._report(error)
        self.problem = error.message

    def recovered(self) -> None:
        """The transport works: one recovery event if it was failing."""
        if self.problem is not None:
            self.problem = None
            self._report(None, recovered=True)

    def note_attempt(self, *, first_only: bool = False) -> None:
        """Start the reconnection interval now (``first_only``: unless it already started)."""
        if not (first_only and self.last_attempt != float("-inf")):
            self.last_attempt = self.clock.now()

    def require_attempt_due(self, what: str) -> None:
        """Raise :class:`DeviceDisconnectedError` ("``what`` (next reconnection attempt in ...)")
        unless ``reconnect_interval_s`` has passed since the last attempt."""
        wait = self.reconnect_interval_s - (self.clock.now() - self.last_attempt)
        if wait > 0:
            raise DeviceDisconnectedError(self.device, f"{what} (next reconnection attempt in {wait:.2f} s)")
