"""The named eye expressions, drawn from primitive shapes on a 128x128 screen.

Kept as pure data so every eye driver (serial display, fake, browser) shows the same face.
"""

from __future__ import annotations

from mini_hw.devices.eyes import SCREEN_SIZE, Circle, Clear, Expression, EyeSide, Line, Rectangle, Shape
from mini_hw.devices.leds import RGB

BLACK = RGB(0, 0, 0)
IRIS = RGB(40, 120, 255)
WHITE = RGB(255, 255, 255)
C = SCREEN_SIZE // 2


def expression_shapes(expression: Expression, eye: EyeSide) -> list[Shape]:
    """The shapes that draw ``expression`` on the ``eye`` screen, starting with a clear."""
    mirror = 1 if eye == "left" else -1
    open_eye: list[Shape] = [Clear(BLACK), Circle(C, C, 50, WHITE), Circle(C, C, 26, IRIS), Circle(C, C, 12, BLACK)]
    if expression is Expression.OPEN:
        return open_eye
    if expression is Expression.CLOSED:
        return [Clear(BLACK), Rectangle(14, C - 3, SCREEN_SIZE - 15, C + 3, WHITE)]
    if expression is Expression.BLINK:
        # The middle of a blink: the lids almost shut over the iris.
        return [
            *open_eye,
            Rectangle(0, 0, SCREEN_SIZE - 1, C - 8, BLACK),
            Rectangle(0, C + 8, SCREEN_SIZE - 1, SCREEN_SIZE - 1, BLACK),
        ]
    if expression is Expression.HAPPY:
        # A smiling eye: the lower half hidden by an arc-shaped cheek.
        return [*open_eye, Circle(C, SCREEN_SIZE - 8, 56, BLACK)]
    if expression is Expression.SAD:
        # The outer upper lid droops.
        x_outer = 0 if mirror == 1 else SCREEN_SIZE - 1
        x_inner = SCREEN_SIZE - 1 if mirror == 1 else 0
        lid: list[Shape] = [Line(x_outer, C - 10 + dy, x_inner, 10 + dy, BLACK) for dy in range(0, 40, 2)]
        return [*open_eye, Rectangle(0, 0, SCREEN_SIZE - 1, 10, BLACK), *lid]
    if expression is Expression.SURPRISED:
        return [Clear(BLACK), Circle(C, C, 60, WHITE), Circle(C, C, 18, IRIS), Circle(C, C, 8, BLACK)]
    if expression is Expression.SLEEPY:
        return [*open_eye, Rectangle(0, 0, SCREEN_SIZE - 1, C + 4, BLACK)]
    raise ValueError(f"no drawing for expression {expression!r}")
