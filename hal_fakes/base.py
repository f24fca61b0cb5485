"""What every fake shares: a command log, fault injection, and the open/close checks."""

from __future__ import annotations

from typing import Any

from hal_fakes.faults import FaultMixin
from hal_fakes.recorder import CommandLog
from mini_hw.clock import Clock
from mini_hw.errors import DeviceInitError


class FakeDevice(FaultMixin):
    """Mixed in before a device interface: ``class FakeLeds(FakeDevice, Leds)``.

    Each instance owns all of its state (nothing at class or module level), so two fake robots
    in one process never see each other.
    """

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self.commands = CommandLog()
        self._init_fault()

    def _open(self) -> None:
        if self.fault in ("timeout", "disconnect"):
            raise DeviceInitError(self.name, f"cannot open: injected fault {self.fault!r}")
        self.commands.record(self.clock.now(), "open")

    def _close(self) -> None:
        self.commands.record(self.clock.now(), "close")

    def _record(self, name: str, **args: Any) -> None:
        """Check the fault state for operation ``name``, then log it."""
        self._check_fault(name)
        self.commands.record(self.clock.now(), name, **args)
