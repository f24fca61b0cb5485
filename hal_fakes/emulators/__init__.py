"""Emulators of Mini's boards and devices, speaking the real protocols on virtual transports.

The body board's emulator (:mod:`hal_fakes.emulators.bodyboard`) answers on a python-can bus.
The serial devices' emulators open a pty each, behave on it like the real device, and can run in
a thread of the test process or as their own process (``python -m hal_fakes.emulators.dynamixel``,
``python -m hal_fakes.emulators.goldelox``) printing the pty's path on their first line of output.
The real drivers talk to them through pyserial exactly as they talk to the hardware.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hal_fakes.emulators.pty import PtyEmulator

if TYPE_CHECKING:
    from hal_fakes.emulators.dynamixel import DynamixelEmulator
    from hal_fakes.emulators.goldelox import GoldeloxEmulator

__all__ = ["DynamixelEmulator", "GoldeloxEmulator", "PtyEmulator"]


def __getattr__(name: str) -> Any:
    # Lazy, so that ``python -m hal_fakes.emulators.dynamixel`` does not import its own module
    # twice (runpy warns about that).
    if name == "DynamixelEmulator":
        from hal_fakes.emulators.dynamixel import DynamixelEmulator

        return DynamixelEmulator
    if name == "GoldeloxEmulator":
        from hal_fakes.emulators.goldelox import GoldeloxEmulator

        return GoldeloxEmulator
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
