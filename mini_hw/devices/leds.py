"""Mini's RGB LEDs: a beating heart, two cheeks and an 8-LED vu-meter mouth."""

from __future__ import annotations

import abc
from dataclasses import dataclass, replace
from typing import Any, Literal

from mini_hw.clock import Clock
from mini_hw.device import Device
from mini_hw.errors import InvalidCommandError

CheekSide = Literal["left", "right"]
MOUTH_LEDS = 8


@dataclass(frozen=True)
class RGB:
    """A colour; each channel 0-255."""

    r: int
    g: int
    b: int

    def __post_init__(self) -> None:
        for channel, value in (("r", self.r), ("g", self.g), ("b", self.b)):
            if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 255:
                raise ValueError(f"RGB channel {channel} must be an int in 0-255, got {value!r}")

    def scaled(self, factor: float) -> RGB:
        """This colour dimmed by ``factor`` in [0, 1]."""
        return RGB(*(int(round(c * factor)) for c in (self.r, self.g, self.b)))

    @classmethod
    def from_hex(cls, text: str) -> RGB:
        """Parse ``"#rrggbb"`` or ``"rrggbb"``."""
        digits = text.removeprefix("#")
        if len(digits) != 6:
            raise ValueError(f"colour must be #rrggbb, got {text!r}")
        return cls(int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))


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


class Leds(Device):
    """The body LEDs. Arguments are validated before anything reaches the hardware."""

    kind = "leds"

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._state = LedState()

    def state(self) -> LedState:
        """What the LEDs were last told to show."""
        return self._state

    def set_heart(self, color: RGB, bpm: float | None = None) -> None:
        """Heart colour and, when given, beat rate (0-240 bpm; 0 = steady)."""
        self._require_open()
        bpm = self._state.heart_bpm if bpm is None else float(bpm)
        if not 0.0 <= bpm <= MAX_HEART_BPM:
            raise InvalidCommandError(self.name, f"heart bpm must be in 0-{MAX_HEART_BPM:g}, got {bpm}")
        self._set_heart(color, bpm)
        self._state = replace(self._state, heart=color, heart_bpm=bpm)

    def set_cheek(self, side: CheekSide, color: RGB) -> None:
        """One cheek's colour."""
        self._require_open()
        if side not in ("left", "right"):
            raise InvalidCommandError(self.name, f"cheek side must be 'left' or 'right', got {side!r}")
        self._set_cheek(side, color)
        if side == "left":
            self._state = replace(self._state, left_cheek=color)
        else:
            self._state = replace(self._state, right_cheek=color)

    def set_cheeks(self, color: RGB) -> None:
        """Both cheeks the same colour."""
        self.set_cheek("left", color)
        self.set_cheek("right", color)

    def set_mouth(self, level: int, color: RGB | None = None) -> None:
        """Light ``level`` (0-8) of the mouth's LEDs, in ``color`` (default: unchanged)."""
        self._require_open()
        if isinstance(level, bool) or not isinstance(level, int) or not 0 <= level <= MOUTH_LEDS:
            raise InvalidCommandError(self.name, f"mouth level must be an int in 0-{MOUTH_LEDS}, got {level!r}")
        color = self._state.mouth_color if color is None else color
        self._set_mouth(level, color)
        self._state = replace(self._state, mouth_level=level, mouth_color=color)

    def set_brightness(self, brightness: float) -> None:
        """Global brightness in [0, 1]."""
        self._require_open()
        if not 0.0 <= brightness <= 1.0:
            raise InvalidCommandError(self.name, f"brightness must be in [0, 1], got {brightness}")
        self._set_brightness(float(brightness))
        self._state = replace(self._state, brightness=float(brightness))

    def all_off(self) -> None:
        """Turn every LED off (keeps the brightness setting)."""
        self.set_heart(OFF, 0.0)
        self.set_cheeks(OFF)
        self.set_mouth(0)

    @abc.abstractmethod
    def _set_heart(self, color: RGB, bpm: float) -> None: ...

    @abc.abstractmethod
    def _set_cheek(self, side: CheekSide, color: RGB) -> None: ...

    @abc.abstractmethod
    def _set_mouth(self, level: int, color: RGB) -> None: ...

    @abc.abstractmethod
    def _set_brightness(self, brightness: float) -> None: ...
