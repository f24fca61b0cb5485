"""One 4D Systems display on its own serial port: commands, ACK/NAK checking, replies, baud change.

Each command waits for the display's answer before the next is sent (the display has a small
input buffer and executes commands one at a time). ACK (0x06) means done; NAK or any other byte
raises :class:`DisplayNakError`; silence for ``timeout_s`` raises :class:`DeviceTimeoutError`. A
failed port raises :class:`DeviceDisconnectedError`. Every message names the display ("left eye").
"""

from __future__ import annotations

import threading

import serial

from drivers.goldelox.commands import ACK, NAK, CommandSet, rgb565
from drivers.serial_port import SerialOwner, SerialPort
from mini_hw.devices.leds import RGB
from mini_hw.errors import DeviceOperationError, DeviceTimeoutError

SETBAUD_ACK_DELAY_S = 0.1
"""The display answers ``setbaudWait`` at the new rate about 100 ms after the command."""


class DisplayNakError(DeviceOperationError):
    """The display refused a command (answered NAK or an unexpected byte)."""

    def __init__(self, device: str, message: str, reply: int) -> None:
        self.reply = reply
        super().__init__(device, message)


class GoldeloxDisplay(SerialOwner):
    """A display behind a pyserial URL, speaking ``commands`` (Goldelox by default)."""

    def __init__(
        self,
        device: str,
        label: str,
        url: str,
        baudrate: int,
        commands: CommandSet,
        *,
        timeout_s: float = 0.5,
    ) -> None:
        self.device = device
        self.label = label
        """How errors name this display, e.g. ``"left eye"``."""
        self.url = url
        self.baudrate = baudrate
        self.commands = commands
        self.timeout_s = timeout_s
        self._serial = SerialPort(device, url, baudrate, timeout_s=timeout_s, label=label)
        self._lock = threading.RLock()
        self._bg: int | None = None
        self.tx_bytes = 0
        self.commands_sent = 0

    # -- port ------------------------------------------------------------------------------------
    def open(self) -> None:
        with self._lock:
            if self._serial.is_open:
                return
            self._serial.baudrate = self.baudrate
            self._serial.open()
            self._bg = None

    # -- one command -----------------------------------------------------------------------------
    def execute(self, name: str, *args: int) -> int | str | None:
        """Send one command and check the answer; return its value (word or string) if it has one."""
        return self._transact(name, self.commands.encode(name, *args))

    def _transact(self, name: str, packet: bytes, *, baudrate_after: int | None = None) -> int | str | None:
        command = self.commands[name]
        with self._lock:
            port = self._serial.require()
            try:
                if port.in_waiting:
                    port.reset_input_buffer()  # a late answer to an earlier command
                port.write(packet)
                self.tx_bytes += len(packet)
                self.commands_sent += 1
                if baudrate_after is not None:
                    port.flush()
                    port.baudrate = baudrate_after
                    self.baudrate = baudrate_after
                    port.timeout = self.timeout_s + SETBAUD_ACK_DELAY_S
                try:
                    answer = port.read(1)
                finally:
                    if baudrate_after is not None:
                        port.timeout = self.timeout_s
                if not answer:
                    raise DeviceTimeoutError(
                        self.device, f"{self.label}: no answer to {name} within {self.timeout_s * 1000:.0f} ms"
                    )
                if answer[0] != ACK:
                    what = "NAK" if answer[0] == NAK else "unexpected byte"
                    raise DisplayNakError(
                        self.device, f"{self.label}: {name} refused ({what} 0x{answer[0]:02X})", answer[0]
                    )
                if command.reply == "ack":
                    return None
                word = self._read_exact(port, 2, name)
                value = (word[0] << 8) | word[1]
                if command.reply == "word":
                    return value
                text = self._read_exact(port, value, name) if value else b""
                return text.decode("ascii", errors="replace")
            except (DeviceTimeoutError, DisplayNakError):
                raise
            except serial.SerialTimeoutException as exc:
                raise DeviceTimeoutError(self.device, f"{self.label}: writing {name} timed out") from exc
            except (serial.SerialException, OSError) as exc:
                raise self._port_failed(exc) from exc

    def _read_exact(self, port: serial.SerialBase, size: int, name: str) -> bytes:
        data = port.read(size)
        if len(data) != size:
            raise DeviceTimeoutError(self.device, f"{self.label}: {name} reply cut short ({len(data)} of {size} bytes)")
        return bytes(data)

    # -- the commands Mini uses --------------------------------------------------------------------
    def clear(self, color: RGB) -> None:
        """Fill the screen with ``color`` (background colour, then clear screen)."""
        word = rgb565(color)
        if word != self._bg:
            self.execute("gfx_BGcolour", word)
            self._bg = word
        self.execute("gfx_Cls")

    def circle(self, x: int, y: int, r: int, color: RGB, filled: bool = True) -> None:
        self.execute("gfx_CircleFilled" if filled else "gfx_Circle", x, y, r, rgb565(color))

    def rectangle(self, x1: int, y1: int, x2: int, y2: int, color: RGB, filled: bool = True) -> None:
        self.execute("gfx_RectangleFilled" if filled else "gfx_Rectangle", x1, y1, x2, y2, rgb565(color))

    def line(self, x1: int, y1: int, x2: int, y2: int, color: RGB) -> None:
        self.execute("gfx_Line", x1, y1, x2, y2, rgb565(color))

    def put_pixel(self, x: int, y: int, color: RGB) -> None:
        self.execute("gfx_PutPixel", x, y, rgb565(color))

    def get_pixel(self, x: int, y: int) -> int:
        """The RGB565 word of one pixel."""
        value = self.execute("gfx_GetPixel", x, y)
        assert isinstance(value, int)
        return value

    def contrast(self, level: int) -> None:
        """Brightness 0-15 on uOLED displays (0 puts the display in low-power mode)."""
        if not 0 <= level <= 15:
            raise ValueError(f"contrast must be 0-15, got {level}")
        self.execute("gfx_Contrast", level)

    def model(self) -> str:
        """The display's model name (``sys_GetModel``), e.g. ``"uOLED-128-G2"``."""
        value = self.execute("sys_GetModel")
        return str(value)

    def version(self) -> int:
        value = self.execute("sys_GetVersion")
        assert isinstance(value, int)
        return value

    def text(self, text: str) -> None:
        """Print ASCII text at the text cursor (``putstr``)."""
        self._transact("putstr", self.commands.encode_text(text))

    def set_baudrate(self, baudrate: int) -> None:
        """``setbaudWait``: switch display and port to ``baudrate`` (the ACK comes at the new rate)."""
        divisor = self.commands.baud_divisors.get(baudrate)
        if divisor is None:
            known = ", ".join(str(b) for b in sorted(self.commands.baud_divisors))
            raise ValueError(f"{self.label}: {baudrate} baud is not available (choose from {known})")
        self._transact("setbaudWait", self.commands.encode("setbaudWait", divisor), baudrate_after=baudrate)

    def reopen_at(self, baudrate: int) -> None:
        """Change only our side's baud rate (to find a display left at another rate)."""
        with self._lock:
            self.baudrate = baudrate
            self._serial.baudrate = baudrate
            port = self._serial.port
            if port is not None:
                try:
                    port.baudrate = baudrate
                    port.reset_input_buffer()
                except (serial.SerialException, OSError) as exc:
                    raise self._port_failed(exc) from exc
