"""Body detection on the depth stream (paper, section 5.1): movement filter, then torso detector.

The camera is static on the robot's base, so whatever does not move (the table, a chair, the wall)
is first removed by the :class:`MovementFilter`; the :class:`TorsoDetector` then looks, row by row,
for a span that starts where the depth falls sharply (something closer begins) and ends where it
rises again, at least 30 pixels wide: the chest of a user in front of the robot. Both are
vectorised with numpy (no Python loop over pixels).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dms.perception._frames import depth_to_mm
from dms.perception.params import MovementParams, TorsoParams
from mini_hw.errors import FrameError

_FAR_MM = 30000
"""Stand-in depth for invalid pixels: they count as "far away" (nothing in range). It fits an
``int16`` so that neighbour differences of valid (<= 1.5 m... 30 m) depths never overflow."""


@functools.lru_cache(maxsize=8)
def _grey_table(min_mm: int, max_mm: int) -> npt.NDArray[np.uint8]:
    span = max(max_mm - min_mm, 1)
    mm = np.arange(65536, dtype=np.int64)
    table = (np.clip(mm, min_mm, max_mm) - min_mm) * 254 // span + 1
    table[0] = 0
    return table.astype(np.uint8)


def grey_code(depth_mm: npt.NDArray[np.uint16], min_mm: int, max_mm: int) -> npt.NDArray[np.uint8]:
    """Depth coded as grey levels: invalid (0) is 0, ``min_mm``..``max_mm`` maps onto 1..255
    (one table look-up per pixel)."""
    return _grey_table(min_mm, max_mm)[depth_mm]


class MovementFilter:
    """Keeps the points of the depth map that moved recently, nulls the static ones.

    Each point's grey-coded depth is compared with a reference; a change above ``tau_grey`` sets
    its mask to ``mask_max``, otherwise the mask decays by one per frame. Points whose mask is 0
    are nulled in the output. The first frame only initialises the reference, so it is all null.
    """

    def __init__(self, params: MovementParams | None = None, *, min_mm: int = 200, max_mm: int = 1500) -> None:
        self.params = params or MovementParams()
        self.min_mm = min_mm
        self.max_mm = max_mm
        self._reference: npt.NDArray[np.uint8] | None = None
        self._mask: npt.NDArray[np.uint16] | None = None

    @property
    def mask(self) -> npt.NDArray[np.uint16] | None:
        """The movement mask (frames of life left per point), ``None`` before the first frame."""
        return self._mask

    def reset(self) -> None:
        """Forget the reference and the mask (the next frame starts over)."""
        self._reference = None
        self._mask = None

    def apply(self, depth_mm: npt.NDArray[np.uint16]) -> npt.NDArray[np.uint16]:
        """Filter one depth map (``uint16`` mm, 0 invalid, already range-checked)."""
        import cv2

        grey = grey_code(depth_mm, self.min_mm, self.max_mm)
        if self._reference is None or self._mask is None or self._reference.shape != grey.shape:
            if self._reference is not None and self._reference.shape != grey.shape:
                raise FrameError(
                    "movement filter",
                    f"depth shape changed from {self._reference.shape} to {grey.shape}; call reset() first",
                )
            self._reference = grey
            self._mask = np.zeros(grey.shape, np.uint16)
            return np.zeros_like(depth_mm)
        moved = cv2.absdiff(grey, self._reference) > self.params.tau_grey
        mask = self._mask
        np.subtract(mask, 1, out=mask, where=mask > 0)
        mask[moved] = self.params.mask_max
        if self.params.reference == "previous":
            self._reference = grey
        else:
            self._reference[moved] = grey[moved]
        return np.where(mask > 0, depth_mm, np.uint16(0))


def change_matrix(
    depth_mm: npt.NDArray[np.uint16], theta_mm: float, *, far_beyond_border: bool = False
) -> npt.NDArray[np.int8]:
    """The paper's change matrix C, shape ``(h, w - 1)``: entry ``[r, i]`` compares pixels ``i`` and
    ``i + 1`` of row ``r``: +1 where the depth falls by more than ``theta_mm``, -1 where it rises
    by more, 0 otherwise. Invalid (0) pixels count as far away.

    With ``far_beyond_border`` the row is first padded with one far pixel on each side, so the
    matrix is ``(h, w + 1)`` and entry ``[r, i]`` compares padded pixels ``i`` and ``i + 1``
    (image pixels ``i - 1`` and ``i``)."""
    if far_beyond_border:
        depth_mm = np.pad(depth_mm, ((0, 0), (1, 1)))
    z = depth_mm.astype(np.int16)  # valid depths are <= max range, far below 32767
    z[depth_mm == 0] = _FAR_MM
    z[depth_mm > _FAR_MM] = _FAR_MM
    step = z[:, 1:] - z[:, :-1]
    return (step < -theta_mm).astype(np.int8) - (step > theta_mm).astype(np.int8)


@dataclass(frozen=True)
class TorsoCandidates:
    """Spans between a fall and the next rise of the change matrix that are wide enough.

    ``rows[k]`` is the image row of candidate ``k``; its pixels are ``starts[k]`` (first near
    pixel) to ``ends[k]`` (last near pixel) inclusive.
    """

    rows: npt.NDArray[np.intp]
    starts: npt.NDArray[np.intp]
    ends: npt.NDArray[np.intp]

    @property
    def widths(self) -> npt.NDArray[np.intp]:
        return self.ends - self.starts + 1

    @property
    def row_count(self) -> int:
        """Number of distinct rows holding a candidate."""
        return int(np.unique(self.rows).size)

    def __len__(self) -> int:
        return int(self.rows.size)


class TorsoDetector:
    """Finds torso-shaped spans in a (movement-filtered) depth map."""

    def __init__(self, params: TorsoParams | None = None) -> None:
        self.params = params or TorsoParams()

    def candidates(self, depth_mm: npt.NDArray[np.uint16]) -> TorsoCandidates:
        """Every fall-then-rise span at least ``min_width_px`` wide, all rows at once."""
        pad = self.params.far_beyond_border
        c = change_matrix(depth_mm, self.params.theta_change_m * 1000.0, far_beyond_border=pad)
        w1 = c.shape[1]
        flat = np.flatnonzero(c)
        if flat.size < 2:
            empty = np.zeros(0, np.intp)
            return TorsoCandidates(empty, empty, empty)
        rows, cols = np.divmod(flat, w1)
        vals = c.ravel()[flat]
        # A candidate is a fall immediately followed (in the same row) by a rise.
        pair = (rows[:-1] == rows[1:]) & (vals[:-1] == 1) & (vals[1:] == -1)
        # The fall between pixels a and a+1, the rise between b and b+1: the near span is a+1..b.
        width = cols[1:] - cols[:-1]
        keep = pair & (width >= self.params.min_width_px)
        shift = 1 if pad else 0  # padded columns are one to the right of the image's
        return TorsoCandidates(rows[:-1][keep], cols[:-1][keep] + 1 - shift, cols[1:][keep] - shift)

    def detect(self, depth_mm: npt.NDArray[np.uint16]) -> bool:
        """True when at least ``min_rows`` rows hold a candidate."""
        return self.candidates(depth_mm).row_count >= self.params.min_rows


class BodyDetector:
    """Movement filter + torso detector: ``update(depth_mm) -> bool`` per depth frame.

    It keeps the movement mask between calls, so feed it every frame in order. ``depth_mm`` is a
    2-D array in millimetres (integer, or float with NaN for no reading); pixels outside the
    camera's range and, when ``confidence`` is given, below ``min_confidence`` are invalid.
    """

    def __init__(
        self,
        movement: MovementParams | None = None,
        torso: TorsoParams | None = None,
        *,
        min_range_mm: int = 200,
        max_range_mm: int = 1500,
    ) -> None:
        self.movement = MovementFilter(movement, min_mm=min_range_mm, max_mm=max_range_mm)
        self.torso = TorsoDetector(torso)
        self.min_range_mm = min_range_mm
        self.max_range_mm = max_range_mm
        self.last_filtered: npt.NDArray[np.uint16] | None = None
        """The last movement-filtered depth map (for display and debugging)."""
        self.last_candidates: TorsoCandidates | None = None

    def reset(self) -> None:
        self.movement.reset()
        self.last_filtered = None
        self.last_candidates = None

    def update(self, depth_mm: object, confidence: object | None = None) -> bool:
        """Process one depth frame; True when a torso is seen. Raises :class:`FrameError` for a
        frame that is not a 2-D numeric array (or whose shape differs from the previous ones)."""
        mm = depth_to_mm(depth_mm, self.min_range_mm, self.max_range_mm, "body detector")
        if confidence is not None and self.movement.params.min_confidence > 0:
            if not isinstance(confidence, np.ndarray) or confidence.shape != mm.shape:
                shape = getattr(confidence, "shape", None)
                raise FrameError("body detector", f"confidence must be an array of shape {mm.shape}, got {shape}")
            mm = np.where(confidence >= self.movement.params.min_confidence, mm, np.uint16(0))
        filtered = self.movement.apply(mm)
        self.last_filtered = filtered
        self.last_candidates = self.torso.candidates(filtered)
        return self.last_candidates.row_count >= self.torso.params.min_rows
