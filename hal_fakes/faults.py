"""Fault injection shared by every fake.

A fake in a fault state raises exactly the errors a real driver raises in that situation, so code
written against the HAL can be tested for them without hardware:

- ``timeout``: every operation raises :class:`DeviceTimeoutError`;
- ``disconnect``: every operation raises :class:`DeviceDisconnectedError` and ``health()`` fails;
- ``frozen``: operations succeed but sensor feedback stops changing (servo positions stay put, the
  camera repeats its last frame, no new touch/speech/tablet events).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from mini_hw.device import Device, DeviceHealth
from mini_hw.errors import DeviceDisconnectedError, DeviceTimeoutError

FaultKind = Literal["none", "timeout", "disconnect", "frozen"]
FAULT_KINDS: tuple[str, ...] = ("none", "timeout", "disconnect", "frozen")


@dataclass(frozen=True)
class FakeParams:
    """Parameters every fake accepts."""

    fault: FaultKind = "none"
    """Start in this fault state (see :mod:`hal_fakes.faults`)."""


class FaultMixin(Device):
    """Adds ``inject_fault``/``clear_fault`` and the checks fakes call before each operation."""

    _fault: str = "none"

    def _init_fault(self) -> None:
        self._fault = getattr(self.params, "fault", "none")

    @property
    def fault(self) -> str:
        """The current fault state."""
        return self._fault

    def inject_fault(self, kind: FaultKind) -> None:
        """Enter a fault state; a ``disconnect`` is also reported as a fault event."""
        if kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault {kind!r} (known: {', '.join(FAULT_KINDS)})")
        self._fault = kind
        if kind == "disconnect":
            self._report_fault(DeviceDisconnectedError(self.name, "fake device disconnected"))
        elif kind == "timeout":
            self._report_fault(DeviceTimeoutError(self.name, "fake device stopped answering"))

    def clear_fault(self) -> None:
        """Back to normal operation; reported as a recovery event if there was a fault."""
        was = self._fault
        self._fault = "none"
        if was in ("disconnect", "timeout"):
            self._report_fault(None, recovered=True)

    @property
    def frozen(self) -> bool:
        return self._fault == "frozen"

    def _check_fault(self, operation: str) -> None:
        """Raise what a real driver would raise for ``operation`` in the current fault state."""
        if self._fault == "timeout":
            raise DeviceTimeoutError(self.name, f"{operation}: no answer (injected timeout)")
        if self._fault == "disconnect":
            raise DeviceDisconnectedError(self.name, f"{operation}: device disconnected (injected)")

    def health(self) -> DeviceHealth:
        if not self.is_open:
            return DeviceHealth(False, "closed")
        if self._fault in ("timeout", "disconnect"):
            return DeviceHealth(False, f"injected fault: {self._fault}")
        return DeviceHealth(True, "frozen feedback (injected)" if self.frozen else "")
