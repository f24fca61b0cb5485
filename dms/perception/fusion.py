"""Merging body and face detections over a window of frames (paper, section 5.3)."""

from __future__ import annotations

from collections import deque

from dms.user_position import Detection


class FusionWindow:
    """Counts body (b) and face (f) detections over the last ``size`` frames.

    With N the window size: *near* if b > 2N/3 and f < N/3; *far* if f > 2N/3 and b < N/3; *not
    detected* if b < N/3 and f < N/3; in any other case the previous answer stands. Thresholds
    are against the full window even before ``size`` frames have been seen, so the first answer
    other than "not detected" needs more than 2N/3 frames. Comparisons are in integers (3b > 2N).
    """

    def __init__(self, size: int = 15) -> None:
        if size < 1:
            raise ValueError(f"window size must be >= 1, got {size}")
        self.size = size
        self._frames: deque[tuple[bool, bool]] = deque(maxlen=size)
        self._bodies = 0
        self._faces = 0
        self.detection = Detection.NONE
        """The current answer."""

    @property
    def bodies(self) -> int:
        return self._bodies

    @property
    def faces(self) -> int:
        return self._faces

    def __len__(self) -> int:
        return len(self._frames)

    def push(self, body: bool, face: bool) -> Detection:
        """Add one frame's results; returns the fused detection."""
        if len(self._frames) == self.size:
            old_body, old_face = self._frames[0]
            self._bodies -= old_body
            self._faces -= old_face
        self._frames.append((bool(body), bool(face)))
        self._bodies += bool(body)
        self._faces += bool(face)
        n3, b3, f3 = self.size, 3 * self._bodies, 3 * self._faces
        if b3 > 2 * n3 and f3 < n3:
            self.detection = Detection.NEAR
        elif f3 > 2 * n3 and b3 < n3:
            self.detection = Detection.FAR
        elif b3 < n3 and f3 < n3:
            self.detection = Detection.NONE
        return self.detection

    def reset(self) -> None:
        self._frames.clear()
        self._bodies = self._faces = 0
        self.detection = Detection.NONE
