"""Byte-level emulators of Mini's serial devices, served on pseudo-terminals.

Each emulator opens a pty, behaves on it like the real device, and can run in a thread of the
test process or as its own process (``python -m hal_fakes.emulators.dynamixel``,
``python -m hal_fakes.emulators.goldelox``) printing the pty's path on its first line of output.
The real drivers talk to them through pyserial exactly as they talk to the hardware.
"""

from hal_fakes.emulators.pty import PtyEmulator

__all__ = ["PtyEmulator"]
