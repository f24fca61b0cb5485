"""4D Systems serial command sets as data: command words, their replies, baud divisors, colours.

Every command is a 16-bit big-endian word followed by 16-bit big-endian arguments; the display
answers ACK (0x06) when it has executed it, anything else (NAK 0x15) when it refuses. Commands
that return something send the ACK and then a word, or a word count and that many characters.
Goldelox (uOLED-128-G2 and friends) and Picaso displays use different words for the same
function, so the command table is a parameter of the driver (``commands = "goldelox"``).

Sources: the Goldelox and Picaso serial command set reference manuals, as encoded in 4D Systems'
``Goldelox_Const4DSerial.h`` / ``Picaso_Const4DSerial.h`` (the words there are signed 16-bit:
``F_gfx_Cls -41`` is ``FF D7``).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

from mini_hw.devices.leds import RGB

ACK = 0x06
NAK = 0x15

Reply = Literal["ack", "word", "string"]


@dataclass(frozen=True)
class Command:
    """A command word, how many word arguments it takes, and what the display answers."""

    word: int
    args: int
    reply: Reply = "ack"


COMMAND_NAMES = (
    "gfx_Cls",
    "gfx_BGcolour",
    "gfx_Circle",
    "gfx_CircleFilled",
    "gfx_Rectangle",
    "gfx_RectangleFilled",
    "gfx_Line",
    "gfx_PutPixel",
    "gfx_GetPixel",
    "gfx_Contrast",
    "sys_GetModel",
    "sys_GetVersion",
    "sys_GetPmmC",
    "setbaudWait",
    "putstr",
)


@dataclass(frozen=True)
class CommandSet:
    """One display family's command words (by 4D Systems' function names) and baud divisors."""

    name: str
    commands: Mapping[str, Command]
    baud_divisors: Mapping[int, int]
    """Baud rate -> the argument ``setbaudWait`` takes for it."""
    width: int = 128
    height: int = 128

    def __post_init__(self) -> None:
        missing = [n for n in COMMAND_NAMES if n not in self.commands]
        if missing:
            raise ValueError(f"command set {self.name!r} lacks {missing}")

    def __getitem__(self, name: str) -> Command:
        return self.commands[name]

    def by_word(self) -> dict[int, tuple[str, Command]]:
        return {c.word: (n, c) for n, c in self.commands.items()}

    def encode(self, name: str, *args: int) -> bytes:
        """The bytes of command ``name`` with its word arguments (``putstr`` takes a string instead)."""
        command = self.commands[name]
        if len(args) != command.args:
            raise ValueError(f"{name} takes {command.args} arguments, got {len(args)}")
        for value in args:
            if not -0x8000 <= value <= 0xFFFF:
                raise ValueError(f"{name}: argument {value} does not fit a 16-bit word")
        return struct.pack(f">{1 + len(args)}H", command.word, *(a & 0xFFFF for a in args))

    def encode_text(self, text: str) -> bytes:
        """``putstr``: the command word and NUL-terminated ASCII text."""
        data = text.encode("ascii", errors="strict")
        if b"\x00" in data:
            raise ValueError("text must not contain NUL")
        return struct.pack(">H", self.commands["putstr"].word) + data + b"\x00"


# Goldelox baud divisors from Goldelox_Const4D.h (actual rate = 3 000 000 / (divisor + 1)).
BAUD_DIVISORS: dict[int, int] = {
    300: 9999,
    600: 4999,
    1200: 2499,
    2400: 1249,
    4800: 624,
    9600: 312,
    14400: 207,
    19200: 155,
    31250: 95,
    38400: 77,
    56000: 53,
    57600: 51,
    115200: 25,
    128000: 22,
    256000: 11,
    300000: 10,
    375000: 8,
    500000: 6,
    600000: 4,
}


def _w(value: int) -> int:
    return value & 0xFFFF


GOLDELOX = CommandSet(
    name="goldelox",
    commands={
        "gfx_Cls": Command(_w(-41), 0),
        "gfx_BGcolour": Command(_w(-146), 1),
        "gfx_Circle": Command(_w(-51), 4),
        "gfx_CircleFilled": Command(_w(-52), 4),
        "gfx_Rectangle": Command(_w(-49), 5),
        "gfx_RectangleFilled": Command(_w(-50), 5),
        "gfx_Line": Command(_w(-46), 5),
        "gfx_PutPixel": Command(_w(-53), 3),
        "gfx_GetPixel": Command(_w(-54), 2, "word"),
        "gfx_Contrast": Command(_w(-154), 1),
        "sys_GetModel": Command(7, 0, "string"),
        "sys_GetVersion": Command(8, 0, "word"),
        "sys_GetPmmC": Command(9, 0, "word"),
        "setbaudWait": Command(11, 1),
        "putstr": Command(6, 0),
    },
    baud_divisors=BAUD_DIVISORS,
)
"""uOLED-128-G2 class displays (Mini's eyes)."""

PICASO = CommandSet(
    name="picaso",
    commands={
        "gfx_Cls": Command(_w(-51), 0),
        "gfx_BGcolour": Command(_w(-92), 1, "word"),
        "gfx_Circle": Command(_w(-61), 4),
        "gfx_CircleFilled": Command(_w(-62), 4),
        "gfx_Rectangle": Command(_w(-59), 5),
        "gfx_RectangleFilled": Command(_w(-60), 5),
        "gfx_Line": Command(_w(-56), 5),
        "gfx_PutPixel": Command(_w(-63), 3),
        "gfx_GetPixel": Command(_w(-64), 2, "word"),
        "gfx_Contrast": Command(_w(-100), 1, "word"),
        "sys_GetModel": Command(26, 0, "string"),
        "sys_GetVersion": Command(27, 0, "word"),
        "sys_GetPmmC": Command(28, 0, "word"),
        "setbaudWait": Command(38, 1),
        "putstr": Command(24, 0),
    },
    baud_divisors=BAUD_DIVISORS,
    width=240,
    height=320,
)
"""Picaso displays (uLCD-28PTU...): other words; BGcolour and Contrast return the old value."""

COMMAND_SETS: dict[str, CommandSet] = {c.name: c for c in (GOLDELOX, PICASO)}


def rgb565(color: RGB) -> int:
    """An RGB colour as the 16-bit RGB565 word the displays use (5 bits red, 6 green, 5 blue)."""
    return ((color.r >> 3) << 11) | ((color.g >> 2) << 5) | (color.b >> 3)


def rgb565_to_rgb(word: int) -> RGB:
    """The RGB colour a RGB565 word shows (low bits replicated, so white stays 255)."""
    r5, g6, b5 = (word >> 11) & 0x1F, (word >> 5) & 0x3F, word & 0x1F
    return RGB((r5 << 3) | (r5 >> 2), (g6 << 2) | (g6 >> 4), (b5 << 3) | (b5 >> 2))
