"""Parameters of the user detector: the ``[perception]`` table of the robot's config.

Defaults are the paper's values (section 5) where it gives them: the depth range 0.2-1.5 m, the
change threshold theta_change = 0.3 m, the 30-pixel torso width, the 15-frame fusion window and
the 10 s confirmation of section 6.1.2. The paper does not give the movement filter's threshold
tau, the mask's maximum, nor the face detector's settings; those defaults are ours, chosen and
measured as described in ``docs/perception.md``.

Read them with ``robot.config.section("perception", PerceptionParams)``; sub-tables
``[perception.movement]``, ``[perception.torso]``, ``[perception.face]``, ``[perception.fusion]``
and ``[perception.identity]`` set the parts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

from dms.perception.identity_params import IdentityParams
from mini_hw.params import Between, FieldError, PathSpec, check_ranges


@dataclass(frozen=True)
class MovementParams:
    """The movement filter (section 5.1)."""

    tau_grey: Annotated[int, Between(0, 255)] = 6
    """A point "moved" when its grey-coded depth differs from the reference by more than this
    many grey levels (0-255 over the depth range; 6 levels is about 31 mm over 0.2-1.5 m)."""
    mask_max: Annotated[int, Between(1, 65535)] = 150
    """Value a moving point's mask is set to; it then decays by one per frame, so a point stays
    alive ``mask_max`` frames after its last movement (150 frames = 5 s at 30 fps)."""
    reference: Literal["last_movement", "previous"] = "last_movement"
    """What a frame is compared with. ``"last_movement"`` (the paper's P^{t-1}, "points associated
    to movements in a previous time step"): each point's grey value when it last moved, so slow
    motion (a seated user swaying) accumulates until it crosses tau. ``"previous"``: the previous
    frame, which only sees motion faster than tau per frame."""
    min_confidence: Annotated[int, Between(0, 65535)] = 0
    """Depth pixels whose confidence is below this are treated as invalid (the DS325 SDK's usual
    threshold is 150-200 on the real sensor; 0 keeps every non-zero depth)."""

    def __post_init__(self) -> None:
        check_ranges(self)  # the ranges declared above are the only ones


@dataclass(frozen=True)
class TorsoParams:
    """The torso detector on the change matrix (section 5.1)."""

    theta_change_m: Annotated[float, Between(0, 10, open_lo=True)] = 0.3
    """A depth step between neighbouring pixels larger than this is a change (paper: 0.3 m)."""
    min_width_px: Annotated[int, Between(1, 100000)] = 30
    """A span between a fall and a rise at least this wide is a torso candidate (paper: 30)."""
    min_rows: Annotated[int, Between(1, 100000)] = 5
    """Rows that must hold a candidate for the frame to count as a body (ours: rejects a single
    noisy row; the paper does not say how candidates are aggregated)."""
    far_beyond_border: bool = False
    """Treat what lies beyond the image's left and right borders as far away, like an invalid
    pixel, so a torso partly out of the view (a user sitting off-centre) or filling its width
    still starts with a fall and ends with a rise (ours). Off by default: then every surface that
    reaches both borders (the table, when the robot's own movement shakes the camera) would be a
    candidate too; the paper's rule needs both edges in the image."""

    def __post_init__(self) -> None:
        check_ranges(self)  # the ranges declared above are the only ones


@dataclass(frozen=True)
class FaceParams:
    """The Viola-Jones face detector (section 5.2), OpenCV's Haar cascade."""

    cascade: Annotated[str, PathSpec("file")] = "haarcascade_frontalface_default.xml"
    """A file name in ``cv2.data.haarcascades``, or a path to a cascade XML file."""
    downscale: Annotated[float, Between(0, 1, open_lo=True)] = 0.5
    """The image is resized by this factor (0 < f <= 1) before detection; cost falls as its square."""
    scale_factor: Annotated[float, Between(1, 10, open_lo=True)] = 1.15
    """``detectMultiScale``'s scaleFactor: step between searched window sizes (> 1)."""
    min_neighbors: Annotated[int, Between(0, 1000)] = 2
    """``detectMultiScale``'s minNeighbors: overlapping hits needed to keep a face. 2 finds every
    rendered face of 48 px or more (3, OpenCV's default, misses ~6 % of them); sporadic false
    positives are voted out by the 15-frame fusion window. Raise it in a cluttered room."""
    min_size_px: Annotated[int, Between(1, 100000)] = 48
    """Smallest face searched, in pixels of the *input* image. 48 px is the cascade's own 24 px
    window at ``downscale`` 0.5; on the DS325's 1280x720 colour image it is a 15 cm face at about
    3.2 m. Smaller faces need a larger ``downscale``, whose cost grows as its square."""
    max_size_px: Annotated[int, Between(0, 100000)] = 0
    """Largest face searched, input pixels (0: no limit)."""
    equalize: bool = False
    """Equalise the grey image's histogram first (more robust to dim rooms; it also amplifies the
    wall's texture, which costs 30-50 % more time)."""
    search_rows: tuple[Annotated[float, Between(0, 1)], Annotated[float, Between(0, 1)]] = (0.0, 0.5)
    """Band of the image searched, as fractions of its height (top, bottom). The camera sits on
    the table looking level, so a face above the table (a user standing, or sitting anywhere in
    the room) projects above its horizon, the image's middle row; searching the upper half costs
    half of the full frame. Use (0.0, 1.0) to search everything (a tilted camera)."""
    track_margin: Annotated[float, Between(0, 10)] = 1.0
    """ROI reuse (ours): after a frame with a face, search only the last face's box grown by this
    many face widths (heights) on each side; a miss there is searched in full in the same frame,
    so recall is the full search's. 1.0 follows a face moving a whole face width between two
    frames (a walk at 1 m/s, 30 fps, moves it a fraction of that). 0: always search the band."""
    track_scale: Annotated[float, Between(0, 10)] = 1.5
    """ROI reuse searches faces of about the last face's size only, from ``1 / track_scale`` to
    ``track_scale`` times its side; the other sizes' windows over a face are the cascade's
    dearest. 1.5 spans three of ``scale_factor``'s 1.15 steps each way, so the hits OpenCV groups
    into a box are the full search's and the box is too (1.25 moved a box by 5 px); a face
    changes size by ~1 % between two frames of a walk. A miss is searched in full in the same
    frame. 0: every size in the ROI."""
    full_search_every: Annotated[int, Between(1, 100000)] = 15
    """While a face is tracked, every this-many-th frame is searched in full anyway, so a second
    face or a face elsewhere in the band is found within that many frames (15: one fusion window,
    0.5 s at 30 fps). 1: every frame in full."""
    change_gate: Annotated[float, Between(0, 255)] = 8.0
    """The change gate (ours): with no face tracked, a frame whose band has no cell whose mean grey
    level moved by more than this since the last full search is not searched (it can hold no
    face the last search did not find unless one appeared without changing the image). 0: off,
    every face-less frame is searched."""
    change_cell_px: Annotated[int, Between(1, 100000)] = 16
    """Side of the change gate's cells, input pixels: the band is averaged over them (which
    averages the sensor's noise away); 16 is a third of the smallest findable face."""
    hold_unchanged: bool = True
    """The hold (ours; needs ``change_gate`` > 0): with a face tracked, a frame whose band has no
    cell that moved by more than ``change_gate`` since the last search keeps the last boxes, for
    at most ``static_search_every - 1`` frames in a row (a still user costs no search). False:
    the tracked face's ROI is searched every frame."""
    body_gate: bool = True
    """The body gate (ours): with no face tracked and a torso in the depth of the same frame (a
    seated user, whose face is above the view), the band is searched only every
    ``static_search_every``-th frame: with bodies in more than 2/3 of the fusion window, the
    paper's fusion says *near* or keeps its answer whatever the faces. False: searched every frame."""
    static_search_every: Annotated[int, Between(1, 100000)] = 15
    """With a gate on, the band is searched at least every this-many-th frame even when nothing
    changed or a torso is seen: the longest an untracked face that appeared without changing the
    image, or beside a torso, waits (15: one fusion window, 0.5 s at 30 fps)."""

    def __post_init__(self) -> None:
        check_ranges(self)  # the ranges declared above are the only ones
        top, bottom = self.search_rows
        if not top < bottom:
            raise FieldError("search_rows", f"must be (top, bottom) with top < bottom, got {list(self.search_rows)}")
        if self.max_size_px and self.max_size_px < self.min_size_px:
            raise FieldError("max_size_px", f"must be 0 or >= min_size_px ({self.min_size_px}), got {self.max_size_px}")


@dataclass(frozen=True)
class FusionParams:
    """Merging body and face detections (section 5.3)."""

    window: Annotated[int, Between(1, 100000)] = 15
    """Frames in the sliding window (paper: 15)."""

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass(frozen=True)
class PerceptionParams:
    """Everything the user detector needs; the ``[perception]`` config table."""

    min_range_mm: Annotated[int, Between(0, 65535)] = 200
    """Depth readings closer than this are invalid (DS325: 0.2 m)."""
    max_range_mm: Annotated[int, Between(0, 65535)] = 1500
    """Depth readings farther than this are invalid (DS325: 1.5 m)."""
    confirm_s: Annotated[float, Between(0, 3600)] = 10.0
    """Confirmation delay of the sitting / standing-up transitions (section 6.1.2)."""
    read_timeout_s: Annotated[float, Between(0, 60)] = 0.2
    """How late a frame may be (beyond one frame period of the camera) before the read counts as
    a timeout."""
    frames_per_read: Annotated[int, Between(1, 1000)] = 1
    """Frames read and processed per :meth:`UserDetector.read_position` call."""
    frame_rate_hz: Annotated[float, Between(0, 1000)] = 0.0
    """Frames per second the detector processes on the robot, between the decision loop's ticks
    (0: every frame the camera gives, at its own rate). The frame-counted settings are adapted to
    it (:func:`dms.perception.params_for_frame_rate`)."""
    opencv_threads: Annotated[int, Between(0, 256)] = 1
    """OpenCV's worker threads (``cv2.setNumThreads``, process-wide), set when a detector is made.
    1 (ours): the cascade runs on the detector's own thread; OpenCV's pool (one thread per core)
    shortens a frame's latency but costs more CPU in total (synchronisation; about 2 ms more per
    frame on the emulated robot, ``docs/performance.md``), and the robot's budget is CPU, not the
    latency of a frame within its 33 ms. 0: OpenCV's own default."""
    movement: MovementParams = field(default_factory=MovementParams)
    torso: TorsoParams = field(default_factory=TorsoParams)
    face: FaceParams = field(default_factory=FaceParams)
    fusion: FusionParams = field(default_factory=FusionParams)
    identity: IdentityParams = field(default_factory=IdentityParams)
    """Face identification (``[perception.identity]``, :mod:`dms.perception.identity`)."""

    def __post_init__(self) -> None:
        check_ranges(self)  # the ranges declared above are the only ones (depth is 16-bit: 65535)
        if not self.min_range_mm < self.max_range_mm:
            why = f"must be above min_range_mm ({self.min_range_mm}), got {self.max_range_mm}"
            raise FieldError("max_range_mm", why)
