"""Depth codes to millimetres: a lookup table measured against a flat wall.

The DS325's depth codes (:func:`drivers.ds325.unpack`) are range-band codes whose relation to
distance is not published. The driver therefore converts them through a table of
``(code, millimetres)`` points measured by ``mini camera calibrate`` and stored in the robot's
config (``depth_codes`` and ``depth_mm`` of the ``[camera]`` table).

Interpolation runs over the *rank* of a code among the codes the camera can produce, not over the
code's value: the middle range skips whole stretches of values (``0x0341..0x0440``...), and
interpolating across such a gap by value would bend the line. A code outside the measured range,
or one that is not a reading (too close, out of range), gives 0, "no reading", as the HAL
defines it; nothing is extrapolated.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from drivers.ds325 import _CODES, FIRST_READING_CODE, LAST_READING_CODE

CODE_SPACE = 4096
"""Codes are 12-bit (:func:`~drivers.ds325.unpack` never sets the top nibble)."""

READING_CODES: npt.NDArray[np.uint16] = np.unique(
    _CODES[(_CODES >= FIRST_READING_CODE) & (_CODES <= LAST_READING_CODE)]
)
"""Every code the camera can produce that is a distance reading, in increasing order."""

_RANK = np.full(CODE_SPACE, -1, np.int32)
_RANK[READING_CODES] = np.arange(len(READING_CODES))


class CalibrationError(ValueError):
    """A calibration table or measurement that cannot be used; the message says why."""


@dataclass(frozen=True)
class DepthTable:
    """Measured points: ``codes[i]`` was read with the wall at ``mm[i]`` millimetres."""

    codes: tuple[int, ...]
    mm: tuple[int, ...]

    def __post_init__(self) -> None:
        if len(self.codes) != len(self.mm):
            raise CalibrationError(f"depth_codes has {len(self.codes)} points but depth_mm has {len(self.mm)}")
        if len(self.codes) < 2:
            raise CalibrationError("a depth table needs at least 2 points")
        for code in self.codes:
            if not 0 <= code < CODE_SPACE or _RANK[code] < 0:
                raise CalibrationError(f"depth code {code:#06x} is not a distance reading of the DS325")
        if any(b <= a for a, b in zip(self.codes, self.codes[1:], strict=False)):
            raise CalibrationError("depth_codes must increase strictly")
        if any(b <= a for a, b in zip(self.mm, self.mm[1:], strict=False)) or self.mm[0] <= 0:
            raise CalibrationError("depth_mm must be > 0 and increase strictly with depth_codes")

    def lookup(self) -> npt.NDArray[np.uint16]:
        """Code -> millimetres for all 4096 codes (0 where there is no reading)."""
        ranks = _RANK[np.asarray(self.codes)]
        mm = np.interp(np.arange(len(READING_CODES)), ranks, np.asarray(self.mm, np.float64))
        inside = (np.arange(len(READING_CODES)) >= ranks[0]) & (np.arange(len(READING_CODES)) <= ranks[-1])
        table = np.zeros(CODE_SPACE, np.uint16)
        table[READING_CODES] = np.where(inside, np.rint(mm), 0).astype(np.uint16)
        return table


def to_mm(depth_code: npt.NDArray[np.uint16], lookup: npt.NDArray[np.uint16]) -> npt.NDArray[np.uint16]:
    """Convert a code image with a table from :meth:`DepthTable.lookup`."""
    return lookup.take(depth_code & (CODE_SPACE - 1))


@dataclass(frozen=True)
class WallReading:
    """What the camera read at one wall distance: the median code of the image's centre."""

    distance_mm: int
    code: int
    valid_fraction: float


def measure_wall(
    codes: Sequence[npt.NDArray[np.uint16]], distance_mm: int, *, window: float = 0.25, min_valid: float = 0.5
) -> WallReading:
    """The median reading code of the centre ``window`` (fraction of each side) over ``codes``."""
    if not codes:
        raise CalibrationError(f"at {distance_mm} mm: no frame captured")
    stack = np.stack(list(codes))
    h, w = stack.shape[1:]
    dh, dw = max(1, int(h * window / 2)), max(1, int(w * window / 2))
    centre = stack[:, h // 2 - dh : h // 2 + dh, w // 2 - dw : w // 2 + dw]
    valid = (centre >= FIRST_READING_CODE) & (centre <= LAST_READING_CODE)
    fraction = float(valid.mean())
    if fraction < min_valid:
        raise CalibrationError(
            f"at {distance_mm} mm: only {fraction:.0%} of the image centre reads a distance "
            "(is the wall in view, flat, and inside the 0.15-1.5 m range?)"
        )
    ranks = _RANK[centre[valid]]
    code = int(READING_CODES[int(np.median(ranks))])
    return WallReading(distance_mm, code, fraction)


def table_from_readings(readings: Sequence[WallReading]) -> DepthTable:
    """The table of a series of wall readings, checking that codes grow with distance."""
    ordered = sorted(readings, key=lambda r: r.distance_mm)
    for a, b in zip(ordered, ordered[1:], strict=False):
        if b.code <= a.code:
            raise CalibrationError(
                f"the code did not grow from {a.distance_mm} mm ({a.code:#06x}) to {b.distance_mm} mm ({b.code:#06x}); "
                "measure again with the wall square to the camera, or use distances further apart"
            )
    return DepthTable(tuple(r.code for r in ordered), tuple(r.distance_mm for r in ordered))


def calibrate(
    capture: Callable[[], npt.NDArray[np.uint16]],
    distances_mm: Sequence[int],
    place_wall: Callable[[int], None],
    *,
    frames: int = 15,
) -> DepthTable:
    """For each distance: ``place_wall(mm)`` (the person moves the wall), capture ``frames`` code images."""
    if len(distances_mm) < 2:
        raise CalibrationError("calibration needs at least 2 wall distances")
    readings = []
    for distance in distances_mm:
        place_wall(distance)
        readings.append(measure_wall([capture() for _ in range(frames)], distance))
    return table_from_readings(readings)
