"""Face detection on the colour stream (paper, section 5.2): Viola-Jones with OpenCV's Haar cascade.

The image is converted to grey, downscaled (the cost of the cascade grows with the number of
pixels searched, so halving each side makes it about four times cheaper), optionally
histogram-equalised, and searched for faces between ``min_size_px`` and ``max_size_px``; boxes
come back in the input image's pixel coordinates.

ROI reuse (ours, for the robot's CPU budget): after a frame with a face, the next frame is
searched only around the last face (``track_margin`` face widths on each side), which costs a
small fraction of the band. Recall is kept: a frame whose ROI search finds nothing is searched
in full at once, and every ``full_search_every``-th frame is searched in full anyway, so a second
face, or a face elsewhere, is found within that many frames. The ROI is searched for faces of
the last one's size only (``track_scale`` times smaller to that many times larger): the windows
of other sizes over a face are the cascade's dearest, as they pass most of its stages.

The change gate (ours, for the same budget): with no face tracked, a frame whose search band has
not changed since the last full search (no cell of ``change_cell_px`` pixels whose mean grey
level moved by more than ``change_gate``) is not searched: it holds no face the last full search
did not find, unless one appeared without changing the image (a head turning to the camera
changes its cells). Every ``static_search_every``-th frame is searched anyway, which bounds the
latency of such a face; a user walking in, however far (beyond the depth range too), changes the
colour image at once.

The hold (ours, with the change gate on): with a face tracked, a frame whose band has not changed
since the last search (the same cells and threshold) keeps the last boxes without searching: the
cascade would find the same face on the same pixels, and a face that moves, turns or leaves
changes its cells. At most ``static_search_every - 1`` frames in a row are held, so a still face
is searched again every fusion window (0.5 s at 30 fps), and held frames count towards
``full_search_every`` as ROI searches do, so a second face is found as soon as without the hold.
A user standing still in front of the robot costs the band's cell means instead of a ROI search.

The body gate (ours): with no face tracked and the depth path seeing a torso in the same frame
(a user seated at the table, whose face is above the colour camera's view), the band is also
searched only every ``static_search_every``-th frame. The paper's fusion (section 5.3) reads a
window with bodies in more than 2/3 of its frames as *near* or keeps its previous answer whatever
the faces, so faces not searched for there change no position; a face that appears beside a
torso is found by the next periodic search and then tracked in its ROI every frame.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from dms.perception._frames import to_grey
from dms.perception.params import FaceParams

Box = tuple[int, int, int, int]
"""``(x, y, w, h)`` in pixels of the input image."""


def _height(image: object) -> int:
    """The image's rows (0 for what is not an array: :func:`to_grey` then says what is wrong)."""
    shape = getattr(image, "shape", None)
    return int(shape[0]) if isinstance(image, np.ndarray) and image.ndim >= 2 and shape else 0


def cascade_path(name: str) -> Path:
    """Resolve a cascade name: an existing path, else a file of ``cv2.data.haarcascades``."""
    import cv2

    path = Path(name)
    if path.is_file():
        return path
    return Path(cv2.data.haarcascades) / name  # type: ignore[attr-defined]


class FaceDetector:
    """``FaceDetector().detect(bgr) -> [(x, y, w, h), ...]``.

    The cascade is loaded once, at construction; a missing or unreadable cascade raises
    :class:`FileNotFoundError` there, not at the first frame.
    """

    def __init__(self, params: FaceParams | None = None) -> None:
        import cv2

        self.params = params or FaceParams()
        path = cascade_path(self.params.cascade)
        if not path.is_file():
            raise FileNotFoundError(f"face cascade not found: {self.params.cascade!r} (looked at {path})")
        self._cascade = cv2.CascadeClassifier(str(path))
        if self._cascade.empty():
            raise FileNotFoundError(f"face cascade could not be loaded: {path}")
        self.cascade_file = path
        window = self._cascade.getOriginalWindowSize()
        self._window = (int(window[0]), int(window[1])) if window[0] > 0 else (24, 24)
        self._last: list[Box] = []
        self._since_full = 0
        self.full_searches = 0
        """Searches of the whole band (the rest were ROI searches around the last face)."""
        self.roi_searches = 0
        """Searches of the ROI around the last face only."""
        self.gated_frames = 0
        """Frames not searched: no face tracked, and a torso seen or the band unchanged."""
        self.held_frames = 0
        """Frames not searched that kept the tracked face's boxes: the band unchanged (the hold)."""
        self._reference: npt.NDArray[np.int16] | None = None
        """The band's cell means at the last search (the change gate's and the hold's reference)."""
        self._since_search = 0

    def reset(self) -> None:
        """Forget the last face: the next frame is searched in full."""
        self._last = []
        self._since_full = 0
        self._reference = None
        self._since_search = 0

    @property
    def min_detectable_px(self) -> int:
        """The smallest face (input pixels) this configuration can find: the larger of
        ``min_size_px`` and the cascade's own window divided by ``downscale``."""
        return max(self.params.min_size_px, math.ceil(max(self._window) / self.params.downscale))

    def detect(self, image: npt.NDArray[np.uint8], *, body: bool = False) -> list[Box]:
        """Faces in a BGR (or grey) ``uint8`` image, as ``(x, y, w, h)`` boxes in its pixels.

        ``body``: the depth path saw a torso in the same frame (the body gate, ``body_gate``).

        Raises :class:`~mini_hw.errors.FrameError` for an image of the wrong dtype or shape.
        """
        p = self.params
        full_h = _height(image)
        row0 = math.floor(p.search_rows[0] * full_h)
        row1 = max(math.ceil(p.search_rows[1] * full_h), row0 + 1)
        # Only the band is converted to grey (a row slice of a contiguous image is contiguous).
        grey = to_grey(image[row0:row1] if row0 > 0 or row1 < full_h else image)
        band_h, full_w = grey.shape
        last = self._last
        cells = self._cells(grey) if p.change_gate > 0 else None
        if (
            last
            and p.hold_unchanged
            and cells is not None
            and self._since_search + 1 < p.static_search_every
            and self._since_full + 1 < p.full_search_every
            and self._unchanged(cells)
        ):
            self._since_search += 1
            self._since_full += 1
            self.held_frames += 1
            return list(last)
        if last and p.track_margin > 0 and self._since_full + 1 < p.full_search_every:
            self._since_full += 1
            self.roi_searches += 1
            x0 = min(b[0] - p.track_margin * b[2] for b in last)
            x1 = max(b[0] + b[2] + p.track_margin * b[2] for b in last)
            y0 = min(b[1] - p.track_margin * b[3] for b in last) - row0
            y1 = max(b[1] + b[3] + p.track_margin * b[3] for b in last) - row0
            c0, c1 = max(0, math.floor(x0)), min(full_w, math.ceil(x1))
            r0, r1 = max(0, math.floor(y0)), min(band_h, math.ceil(y1))
            sizes = None
            if p.track_scale:
                sizes = (min(b[2] for b in last) / p.track_scale, max(b[2] for b in last) * p.track_scale)
            boxes = self._search(grey[r0:r1, c0:c1], c0, r0 + row0, sizes) if r1 > r0 and c1 > c0 else []
            if boxes:
                self._last = boxes
                self._reference = cells
                self._since_search = 0
                return boxes
        if (
            not last
            and self._since_search + 1 < p.static_search_every
            and ((body and p.body_gate) or (cells is not None and self._unchanged(cells)))
        ):
            self._since_search += 1
            self.gated_frames += 1
            return []
        self._reference = cells
        self._since_search = 0
        self._since_full = 0
        self.full_searches += 1
        boxes = self._search(grey, 0, row0)
        self._last = boxes
        return boxes

    def _cells(self, grey: npt.NDArray[np.uint8]) -> npt.NDArray[np.int16]:
        """The band's mean grey level per cell of ``change_cell_px`` input pixels (at least 1x1).

        The band is cut to whole cells first (the last partial row and column of cells, less than
        a cell's side, are left out): OpenCV averages areas of a whole number of pixels eight
        times faster than areas of a fractional one (0.14 against 1.1 ms for a 1280x360 band)."""
        import cv2

        h, w = grey.shape
        cell = self.params.change_cell_px
        rows, cols = max(1, h // cell), max(1, w // cell)
        whole = grey[: min(h, rows * cell), : min(w, cols * cell)]
        return np.asarray(cv2.resize(whole, (cols, rows), interpolation=cv2.INTER_AREA), np.int16)

    def _unchanged(self, cells: npt.NDArray[np.int16]) -> bool:
        """Whether no cell moved by more than ``change_gate`` grey levels since the last search."""
        ref = self._reference
        if ref is None or ref.shape != cells.shape:
            return False
        return int(np.abs(cells - ref).max()) <= self.params.change_gate

    def _search(
        self, grey: npt.NDArray[np.uint8], col0: int, row0: int, sizes: tuple[float, float] | None = None
    ) -> list[Box]:
        """Faces in ``grey`` (a region of the image whose top-left corner is ``(col0, row0)``),
        as boxes in the image's pixels; ``sizes``: only faces between these sides (input pixels),
        within ``min_size_px`` / ``max_size_px``."""
        import cv2

        p = self.params
        h, w = grey.shape
        ds = p.downscale
        if ds < 1.0:
            small = cv2.resize(grey, (max(1, round(w * ds)), max(1, round(h * ds))), interpolation=cv2.INTER_AREA)
        else:
            small = grey
        if p.equalize:
            small = cv2.equalizeHist(small)
        sx = w / small.shape[1]
        sy = h / small.shape[0]
        lo, hi = float(p.min_size_px), float(p.max_size_px)
        if sizes is not None:
            lo, hi = max(lo, sizes[0]), min(hi, sizes[1]) if hi else sizes[1]
        min_side = max(1, math.floor(lo / sx))
        max_side = max(min_side, math.ceil(hi / sx)) if hi else 0
        if min_side > min(small.shape):
            return []
        found = self._cascade.detectMultiScale(
            small,
            scaleFactor=p.scale_factor,
            minNeighbors=p.min_neighbors,
            minSize=(min_side, min_side),
            maxSize=(max_side, max_side) if max_side else (0, 0),
        )
        boxes: list[Box] = []
        for x, y, bw, bh in np.asarray(found, dtype=np.float64).reshape(-1, 4):
            boxes.append((round(x * sx) + col0, round(y * sy) + row0, round(bw * sx), round(bh * sy)))
        return boxes
