"""Mini's eyes: two 128x128 colour OLED screens (4D Systems uOLED), left and right."""

from __future__ import annotations

import abc
import enum
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

from mini_hw import telemetry
from mini_hw.clock import Clock
from mini_hw.device import Device
from mini_hw.devices.checks import check_bool, check_int, type_error
from mini_hw.devices.leds import RGB, check_rgb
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


_COORDINATES: dict[type, tuple[str, ...]] = {
    Circle: ("x", "y", "r"),
    Rectangle: ("x1", "y1", "x2", "y2"),
    Line: ("x1", "y1", "x2", "y2"),
}


def validate_shape(shape: Shape, device: str) -> Shape:
    """Check one shape and return it with plain-int coordinates: it must be one of the shape
    classes, coordinates integers (numpy ones too, no bools), anchor points on the screen,
    a circle's radius 0-128, ``color`` an :class:`RGB` and ``filled`` a bool."""
    if not isinstance(shape, Clear | Circle | Rectangle | Line):
        raise type_error(device, "a shape", "a Clear, Circle, Rectangle or Line", shape)
    values: dict[str, Any] = {"color": check_rgb(device, f"{type(shape).__name__}.color", shape.color)}
    if isinstance(shape, Clear):
        return shape if values["color"] is shape.color else replace(shape, **values)
    limit = SCREEN_SIZE - 1
    for field in _COORDINATES[type(shape)]:
        high = SCREEN_SIZE if field == "r" else limit
        values[field] = check_int(device, f"{type(shape).__name__}.{field}", getattr(shape, field), 0, high)
    if isinstance(shape, Circle | Rectangle):
        values["filled"] = check_bool(device, f"{type(shape).__name__}.filled", shape.filled)
    return replace(shape, **values)


class Eyes(Device):
    """The pair of eye screens."""

    kind = "eyes"

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._expressions: dict[EyeSide, Expression | None] = {"left": None, "right": None}

    def expression(self, eye: EyeSide) -> Expression | None:
        """The expression last shown on ``eye`` (None after custom drawing or at start)."""
        (side,) = self._sides(eye, allow_both=False)
        return self._expressions[side]

    def show(self, expression: Expression | str, eye: EyeSide | None = None) -> None:
        """Show a named expression on one eye, or on both when ``eye`` is None."""
        if not isinstance(expression, str):  # an Expression is a str too
            raise type_error(self.name, "expression", "an Expression or its name", expression)
        try:
            expr = Expression(expression)
        except ValueError:
            names = ", ".join(e.value for e in Expression)
            raise InvalidCommandError(self.name, f"unknown expression {expression!r} (known: {names})") from None
        sides = self._sides(eye, allow_both=True)
        self._require_open()
        for side in sides:
            self._show(side, expr)
            self._expressions[side] = expr
            if telemetry.EYES.subscribed:
                telemetry.EYES.publish(self.clock.now(), {"eye": side, "expression": expr.value})

    def draw(self, eye: EyeSide, shapes: Sequence[Shape]) -> None:
        """Draw ``shapes`` in order on one eye (start with :class:`Clear` for a fresh picture)."""
        (side,) = self._sides(eye, allow_both=False)
        if not isinstance(shapes, list | tuple):
            raise type_error(self.name, "shapes", "a list or tuple of shapes", shapes)
        checked = [validate_shape(shape, self.name) for shape in shapes]
        self._require_open()
        self._draw(side, checked)
        self._expressions[side] = None
        if telemetry.EYES.subscribed:
            telemetry.EYES.publish(self.clock.now(), {"eye": side, "expression": "drawing", "shapes": len(shapes)})

    def _sides(self, eye: EyeSide | None, *, allow_both: bool = True) -> tuple[EyeSide, ...]:
        """The sides ``eye`` names (both for None, when ``allow_both``); drivers use it too."""
        if eye is None and allow_both:
            return EYE_SIDES
        if not isinstance(eye, str):
            raise type_error(self.name, "eye", "'left' or 'right'", eye)
        if eye not in EYE_SIDES:
            raise InvalidCommandError(self.name, f"eye must be 'left' or 'right', got {eye!r}")
        return (eye,)

    def _show(self, eye: EyeSide, expression: Expression) -> None:
        """Driver hook; by default an expression is drawn from primitives."""
        from mini_hw.devices.eye_expressions import expression_shapes

        self._draw(eye, expression_shapes(expression, eye))

    @abc.abstractmethod
    def _draw(self, eye: EyeSide, shapes: list[Shape]) -> None: ...
