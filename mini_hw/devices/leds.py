"""Mini's RGB LEDs: a beating heart, two cheeks and an 8-LED vu-meter mouth."""

from __future__ import annotations

import abc
import threading
from dataclasses import dataclass, replace
from typing import Any, Literal

from mini_hw import telemetry
from mini_hw.clock import Clock
from mini_hw.device import Device
from mini_hw.devices.checks import check_choice, check_int, check_number, is_integer, type_error

CheekSide = Literal["left", "right"]
MOUTH_LEDS = 8


@dataclass(frozen=True)
class RGB:
    """A colour; each channel an int 0-255 (numpy integers are taken as ints)."""

    r: int
    g: int
    b: int

    def __post_init__(self) -> None:
        for channel in ("r", "g", "b"):
            value = getattr(self, channel)
            if not is_integer(value) or not 0 <= value <= 255:
                raise ValueError(f"RGB channel {channel} must be an int in 0-255, got {value!r}")
            object.__setattr__(self, channel, int(value))

    def scaled(self, factor: float) -> RGB:
        """This colour dimmed by ``factor`` in [0, 1]."""
        return RGB(*(int(round(c * factor)) for c in (self.r, self.g, self.b)))

    @classmethod
    def from_hex(cls, text: str) -> RGB:
        """Parse ``"#rrggbb"`` or ``"rrggbb"``; raise ``ValueError`` for anything else."""
        digits = text.removeprefix("#") if isinstance(text, str) else ""
        if len(digits) != 6 or any(c not in "0123456789abcdefABCDEF" for c in digits):
            raise ValueError(f"colour must be #rrggbb, got {text!r}")
        return cls(int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))


def check_rgb(device: str, what: str, value: Any) -> RGB:
    """``value``, which must be an :class:`RGB` (not a name, a hex string or a tuple)."""
    if not isinstance(value, RGB):
        hint = " (use RGB(r, g, b) or RGB.from_hex('#rrggbb'))" if isinstance(value, str | tuple | list) else ""
        raise type_error(device, what, f"an RGB colour{hint}", value)
    return value


OFF = RGB(0, 0, 0)


@dataclass(frozen=True)
class LedState:
    """Everything the LEDs show now.

    ``heart_bpm`` is the heart's beat rate in beats per minute (0 = steady light);
    ``mouth_level`` how many of the 8 mouth LEDs are lit (0-8); ``brightness`` a global
    factor in [0, 1] applied by the hardware to every LED.
    """

    heart: RGB = OFF
    heart_bpm: float = 0.0
    left_cheek: RGB = OFF
    right_cheek: RGB = OFF
    mouth_level: int = 0
    mouth_color: RGB = RGB(255, 255, 255)
    brightness: float = 1.0


MAX_HEART_BPM = 240.0


def _rgb(color: RGB) -> dict[str, int]:
    return {"r": color.r, "g": color.g, "b": color.b}


class Leds(Device):
    """The body LEDs. Arguments are validated before anything reaches the hardware.

    Thread-safe for every driver: the speaker's worker moves the mouth while the decision loop
    sets the heart and cheeks. Each command (check, driver hook, state update) runs under one
    lock, so the state always matches what the hardware was told last and no update is lost.
    :meth:`state` takes no lock (the state is one immutable object), so a driver's reader thread
    may read it while a command waits for the board.
    """

    kind = "leds"

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._state = LedState()
        self._command_lock = threading.RLock()

    def state(self) -> LedState:
        """What the LEDs were last told to show."""
        return self._state

    def set_heart(self, color: RGB, bpm: float | None = None) -> None:
        """Heart colour and, when given, beat rate (0-240 bpm; 0 = steady)."""
        color = check_rgb(self.name, "heart colour", color)
        if bpm is not None:
            bpm = check_number(self.name, "heart bpm", bpm, 0.0, MAX_HEART_BPM)
        with self._command_lock:
            self._require_open()
            beat = self._state.heart_bpm if bpm is None else bpm
            self._set_heart(color, beat)
            self._state = replace(self._state, heart=color, heart_bpm=beat)
            self._publish_state()

    def set_cheek(self, side: CheekSide, color: RGB) -> None:
        """One cheek's colour."""
        side = check_choice(self.name, "cheek side", side, ("left", "right"))  # type: ignore[assignment]
        color = check_rgb(self.name, "cheek colour", color)
        with self._command_lock:
            self._require_open()
            self._set_cheek(side, color)
            if side == "left":
                self._state = replace(self._state, left_cheek=color)
            else:
                self._state = replace(self._state, right_cheek=color)
            self._publish_state()

    def set_cheeks(self, color: RGB) -> None:
        """Both cheeks the same colour."""
        color = check_rgb(self.name, "cheek colour", color)
        with self._command_lock:
            self.set_cheek("left", color)
            self.set_cheek("right", color)

    def set_mouth(self, level: int, color: RGB | None = None) -> None:
        """Light ``level`` (0-8) of the mouth's LEDs, in ``color`` (default: unchanged)."""
        level = check_int(self.name, "mouth level", level, 0, MOUTH_LEDS)
        if color is not None:
            color = check_rgb(self.name, "mouth colour", color)
        with self._command_lock:
            self._require_open()
            shade = self._state.mouth_color if color is None else color
            self._set_mouth(level, shade)
            self._state = replace(self._state, mouth_level=level, mouth_color=shade)
            self._publish_state()

    def set_brightness(self, brightness: float) -> None:
        """Global brightness in [0, 1]."""
        brightness = check_number(self.name, "brightness", brightness, 0.0, 1.0)
        with self._command_lock:
            self._require_open()
            self._set_brightness(brightness)
            self._state = replace(self._state, brightness=brightness)
            self._publish_state()

    def all_off(self) -> None:
        """Turn every LED off (keeps the brightness setting)."""
        with self._command_lock:
            self.set_heart(OFF, 0.0)
            self.set_cheeks(OFF)
            self.set_mouth(0)

    def _publish_state(self) -> None:
        if telemetry.LEDS.subscribed:
            s = self._state
            telemetry.LEDS.publish(self.clock.now(), {
                "heart": _rgb(s.heart), "heart_bpm": s.heart_bpm, "left_cheek": _rgb(s.left_cheek),
                "right_cheek": _rgb(s.right_cheek), "mouth_level": s.mouth_level, "mouth_color": _rgb(s.mouth_color),
                "brightness": s.brightness,
            })  # fmt: skip

    @abc.abstractmethod
    def _set_heart(self, color: RGB, bpm: float) -> None: ...

    @abc.abstractmethod
    def _set_cheek(self, side: CheekSide, color: RGB) -> None: ...

    @abc.abstractmethod
    def _set_mouth(self, level: int, color: RGB) -> None: ...

    @abc.abstractmethod
    def _set_brightness(self, brightness: float) -> None: ...
