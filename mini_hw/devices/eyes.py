"""Mini's eyes: two 128x128 colour OLED screens (4D Systems uOLED), left and right."""

from __future__ import annotations

import abc
import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from mini_hw.clock import Clock
from mini_hw.device import Device
from mini_hw.devices.leds import RGB
from mini_hw.errors import InvalidCommandError

EyeSide = Literal["left", "right"]
EYE_SIDES: tuple[EyeSide, EyeSide] = ("left", "right")
SCREEN_SIZE = 128
"""Width and height of each eye screen in pixels; coordinates run 0..127, origin top-left."""


class Expression(enum.StrEnum):
    OPEN = "open"
    CLOSED = "closed"
    BLINK = "blink"
    HAPPY = "happy"
    SAD = "sad"
    SURPRISED = "surprised"
    SLEEPY = "sleepy"


@dataclass(frozen=True)
class Clear:
    """Fill the whole screen with ``color``."""

    color: RGB = RGB(0, 0, 0)


@dataclass(frozen=True)
class Circle:
    """A circle centred at (x, y) with radius r, in pixels."""

    x: int
    y: int
    r: int
    color: RGB
    filled: bool = True


@dataclass(frozen=True)
class Rectangle:
    """An axis-aligned rectangle between corners (x1, y1) and (x2, y2), inclusive."""

    x1: int
    y1: int
    x2: int
    y2: int
    color: RGB
    filled: bool = True


@dataclass(frozen=True)
class Line:
    """A one-pixel line from (x1, y1) to (x2, y2)."""

    x1: int
    y1: int
    x2: int
    y2: int
    color: RGB


Shape = Clear | Circle | Rectangle | Line


def validate_shape(shape: Shape, device: str) -> None:
    """Reject shapes whose anchor points lie off the screen or whose sizes are negative."""
    if isinstance(shape, Clear):
        return
    if isinstance(shape, Circle):
        points = [(shape.x, shape.y)]
        if shape.r < 0 or shape.r > SCREEN_SIZE:
            raise InvalidCommandError(device, f"circle radius must be in 0-{SCREEN_SIZE}, got {shape.r}")
    elif isinstance(shape, Rectangle | Line):
        points = [(shape.x1, shape.y1), (shape.x2, shape.y2)]
    else:
        raise InvalidCommandError(device, f"not a shape: {shape!r}")
    for x, y in points:
        if not (0 <= x < SCREEN_SIZE and 0 <= y < SCREEN_SIZE):
            raise InvalidCommandError(
                device, f"point ({x}, {y}) of {type(shape).__name__} is off the {SCREEN_SIZE}x{SCREEN_SIZE} screen"
            )


class Eyes(Device):
    """The pair of eye screens."""

    kind = "eyes"

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._expressions: dict[EyeSide, Expression | None] = {"left": None, "right": None}

    def expression(self, eye: EyeSide) -> Expression | None:
        """The expression last shown on ``eye`` (None after custom drawing or at start)."""
        return self._expressions[eye]

    def show(self, expression: Expression | str, eye: EyeSide | None = None) -> None:
        """Show a named expression on one eye, or on both when ``eye`` is None."""
        self._require_open()
        try:
            expr = Expression(expression)
        except ValueError:
            names = ", ".join(e.value for e in Expression)
            raise InvalidCommandError(self.name, f"unknown expression {expression!r} (known: {names})") from None
        for side in self._sides(eye):
            self._show(side, expr)
            self._expressions[side] = expr

    def draw(self, eye: EyeSide, shapes: Sequence[Shape]) -> None:
        """Draw ``shapes`` in order on one eye (start with :class:`Clear` for a fresh picture)."""
        self._require_open()
        (side,) = self._sides(eye)
        for shape in shapes:
            validate_shape(shape, self.name)
        self._draw(side, list(shapes))
        self._expressions[side] = None

    def _sides(self, eye: EyeSide | None) -> tuple[EyeSide, ...]:
        if eye is None:
            return EYE_SIDES
        if eye not in EYE_SIDES:
            raise InvalidCommandError(self.name, f"eye must be 'left' or 'right', got {eye!r}")
        return (eye,)

    def _show(self, eye: EyeSide, expression: Expression) -> None:
        """Driver hook; by default an expression is drawn from primitives."""
        from mini_hw.devices.eye_expressions import expression_shapes

        self._draw(eye, expression_shapes(expression, eye))

    @abc.abstractmethod
    def _draw(self, eye: EyeSide, shapes: list[Shape]) -> None: ...
