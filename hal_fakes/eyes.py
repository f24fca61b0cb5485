"""Fake eye screens with real 128x128 framebuffers, so tests can check what each eye shows."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hal_fakes.base import FakeDevice
from hal_fakes.faults import FakeParams
from mini_hw.devices.eye_expressions import expression_shapes
from mini_hw.devices.eyes import (
    EYE_SIDES,
    SCREEN_SIZE,
    Circle,
    Clear,
    Expression,
    Eyes,
    EyeSide,
    Line,
    Rectangle,
    Shape,
)

_YY, _XX = np.mgrid[0:SCREEN_SIZE, 0:SCREEN_SIZE]


def render(framebuffer: npt.NDArray[np.uint8], shape: Shape) -> None:
    """Draw one shape into an (H, W, 3) RGB framebuffer, clipped to the screen."""
    if isinstance(shape, Clear):
        framebuffer[:] = (shape.color.r, shape.color.g, shape.color.b)
        return
    color = (shape.color.r, shape.color.g, shape.color.b)
    if isinstance(shape, Circle):
        d2 = (_XX - shape.x) ** 2 + (_YY - shape.y) ** 2
        mask = d2 <= shape.r**2 if shape.filled else np.abs(np.sqrt(d2) - shape.r) <= 0.5
        framebuffer[mask] = color
    elif isinstance(shape, Rectangle):
        x1, x2 = sorted((shape.x1, shape.x2))
        y1, y2 = sorted((shape.y1, shape.y2))
        if shape.filled:
            framebuffer[y1 : y2 + 1, x1 : x2 + 1] = color
        else:
            framebuffer[y1 : y2 + 1, [x1, x2]] = color
            framebuffer[[y1, y2], x1 : x2 + 1] = color
    elif isinstance(shape, Line):
        n = max(abs(shape.x2 - shape.x1), abs(shape.y2 - shape.y1)) + 1
        xs = np.rint(np.linspace(shape.x1, shape.x2, n)).astype(int)
        ys = np.rint(np.linspace(shape.y1, shape.y2, n)).astype(int)
        ok = (xs >= 0) & (xs < SCREEN_SIZE) & (ys >= 0) & (ys < SCREEN_SIZE)
        framebuffer[ys[ok], xs[ok]] = color


class FakeEyes(FakeDevice, Eyes):
    """Both eyes; every drawing command is logged and rendered into that eye's framebuffer."""

    Params = FakeParams

    def _open(self) -> None:
        super()._open()
        self._framebuffers = {side: np.zeros((SCREEN_SIZE, SCREEN_SIZE, 3), np.uint8) for side in EYE_SIDES}
        self._expression_cache: dict[tuple[Expression, EyeSide], npt.NDArray[np.uint8]] = {}

    def _show(self, eye: EyeSide, expression: Expression) -> None:
        self._record("show", eye=eye, expression=expression)
        # Every expression starts with a clear, so its picture does not depend on what was shown
        # before: render it once per eye and copy it afterwards (simulations switch often).
        key = (expression, eye)
        picture = self._expression_cache.get(key)
        if picture is None:
            picture = np.zeros((SCREEN_SIZE, SCREEN_SIZE, 3), np.uint8)
            for shape in expression_shapes(expression, eye):
                render(picture, shape)
            self._expression_cache[key] = picture
        self._framebuffers[eye][:] = picture

    def _draw(self, eye: EyeSide, shapes: list[Shape]) -> None:
        self._record("draw", eye=eye, shapes=list(shapes))
        for shape in shapes:
            render(self._framebuffers[eye], shape)

    def framebuffer(self, eye: EyeSide) -> npt.NDArray[np.uint8]:
        """A copy of what ``eye`` shows now: (128, 128, 3) RGB uint8."""
        (side,) = self._sides(eye, allow_both=False)
        self._require_open()
        return self._framebuffers[side].copy()
