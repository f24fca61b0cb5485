"""The Viola-Jones face detector on rendered frames with the shipped photograph (section 5.2)."""

from __future__ import annotations

import numpy as np
import pytest

from dms.perception import FaceDetector, FaceParams
from hal_fakes.world.render import FACE_IMAGE, SceneRenderer, _face_image
from hal_fakes.world.scene import SceneState, StaticScene
from mini_hw.errors import FrameError


@pytest.fixture(scope="module")
def detector() -> FaceDetector:
    return FaceDetector()


@pytest.fixture(scope="module")
def renderer() -> SceneRenderer:
    return SceneRenderer(StaticScene(), seed=3)


def iou(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> float:
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    ix = max(0, min(ax + aw, bx + bw) - max(ax, bx))
    iy = max(0, min(ay + ah, by + bh) - max(ay, by))
    inter = ix * iy
    return inter / (aw * ah + bw * bh - inter)


def test_the_shipped_photograph_is_a_face(detector: FaceDetector) -> None:
    assert FACE_IMAGE.is_file() and (FACE_IMAGE.parent / "SOURCE.txt").is_file()
    image = _face_image()
    boxes = FaceDetector(FaceParams(downscale=1.0, search_rows=(0.0, 1.0))).detect(image)
    assert len(boxes) == 1


def test_recall_over_the_far_range(detector: FaceDetector, renderer: SceneRenderer) -> None:
    """>= 95 % of rendered faces between 2.0 and 3.2 m (face 49-78 px) are found, at the right place."""
    found = total = 0
    for i, d in enumerate(np.linspace(2.0, 3.2, 7)):
        for k, lateral in enumerate((-0.5, 0.0, 0.4)):
            state = SceneState.far(float(d), lateral_m=lateral)
            truth = renderer.face_box(state)
            assert truth is not None and truth[2] >= detector.min_detectable_px
            color, _, _ = renderer.render(state, t=0.3 * k, frame_number=10 * i + k)
            boxes = detector.detect(color)
            total += 1
            found += any(iou(b, truth) > 0.4 for b in boxes)
    assert found / total >= 0.95


def test_boxes_are_in_input_pixels_whatever_the_downscale(renderer: SceneRenderer) -> None:
    state = SceneState.far(2.2, lateral_m=0.3)
    truth = renderer.face_box(state)
    assert truth is not None
    color, _, _ = renderer.render(state)
    for ds in (0.5, 0.75, 1.0):
        boxes = FaceDetector(FaceParams(downscale=ds)).detect(color)
        assert any(iou(b, truth) > 0.4 for b in boxes), (ds, boxes, truth)


def test_no_face_in_the_empty_room_nor_for_a_seated_user(detector: FaceDetector, renderer: SceneRenderer) -> None:
    for k, state in enumerate([SceneState.absent(), SceneState.near(0.5), SceneState.near(0.6, 0.1)]):
        assert renderer.face_box(state) is None
        color, _, _ = renderer.render(state, t=k, frame_number=k)
        assert detector.detect(color) == []


def test_no_face_when_the_user_turns_away(detector: FaceDetector, renderer: SceneRenderer) -> None:
    state = SceneState(present=True, distance_m=2.5, facing=False)
    assert renderer.face_box(state) is None
    assert detector.detect(renderer.render(state)[0]) == []


def test_grey_and_bgra_input(renderer: SceneRenderer) -> None:
    import cv2

    detector = FaceDetector(FaceParams(track_margin=0.0))  # each call a full search: same boxes
    color, _, _ = renderer.render(SceneState.far(2.4))
    grey = cv2.cvtColor(color, cv2.COLOR_BGR2GRAY)
    bgra = cv2.cvtColor(color, cv2.COLOR_BGR2BGRA)
    boxes = detector.detect(color)
    assert boxes and detector.detect(grey) == boxes and detector.detect(bgra) == boxes


def test_too_small_an_image_gives_no_face(detector: FaceDetector) -> None:
    assert detector.detect(np.zeros((20, 20, 3), np.uint8)) == []


def test_min_detectable_px_accounts_for_the_cascade_window() -> None:
    assert FaceDetector(FaceParams(downscale=0.25, min_size_px=30)).min_detectable_px == 96
    assert FaceDetector(FaceParams(downscale=1.0, min_size_px=30)).min_detectable_px == 30


@pytest.mark.parametrize(
    "bad",
    [np.zeros((10, 10, 3), np.float32), np.zeros((10, 10, 2), np.uint8), np.zeros((0, 10, 3), np.uint8), None],
    ids=["float", "2ch", "empty", "none"],
)
def test_malformed_images_are_frame_errors(detector: FaceDetector, bad: object) -> None:
    with pytest.raises(FrameError, match="image"):
        detector.detect(bad)  # type: ignore[arg-type]


def test_a_missing_cascade_fails_at_construction() -> None:
    with pytest.raises(FileNotFoundError, match="no_such_cascade"):
        FaceDetector(FaceParams(cascade="no_such_cascade.xml"))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"downscale": 0},
        {"downscale": 1.5},
        {"scale_factor": 1.0},
        {"min_neighbors": -1},
        {"min_size_px": 0},
        {"max_size_px": 10},
        {"search_rows": (0.5, 0.5)},
        {"search_rows": (-0.1, 1.0)},
    ],
)
def test_bad_face_params(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        FaceParams(**kwargs)  # type: ignore[arg-type]


def test_roi_reuse_finds_what_the_full_search_finds_and_searches_little(renderer: SceneRenderer) -> None:
    """A user walking sideways and away: with ROI reuse every face the full search finds is found
    (and nothing that is not the face), while most frames search only the ROI and every 15th the
    whole band."""
    full = FaceDetector(FaceParams(track_margin=0.0))
    roi = FaceDetector(FaceParams(full_search_every=15))
    for k in range(45):
        state = SceneState.far(2.2 + 0.02 * k, lateral_m=-0.5 + 0.02 * k)
        color, _, _ = renderer.render(state, t=k / 30.0, frame_number=k)
        want, got = full.detect(color), roi.detect(color)
        truth = renderer.face_box(state)
        assert truth is not None
        assert all(iou(b, truth) > 0.3 for b in got), (k, truth, got)
        for box in want:
            assert any(iou(box, b) > 0.5 for b in got), (k, want, got)
    assert full.roi_searches == 0 and full.full_searches == 45
    assert roi.full_searches >= 3 and roi.roi_searches >= 30


def test_a_face_that_leaves_the_roi_is_found_in_the_same_frame(renderer: SceneRenderer) -> None:
    """Recall is the full search's: a miss in the ROI is searched in full at once."""
    det = FaceDetector()
    left, right = SceneState.far(2.4, lateral_m=-0.6), SceneState.far(2.4, lateral_m=0.6)
    assert det.detect(renderer.render(left, t=0.0, frame_number=0)[0])
    truth = renderer.face_box(right)
    assert truth is not None
    boxes = det.detect(renderer.render(right, t=0.03, frame_number=1)[0])
    assert any(iou(b, truth) > 0.4 for b in boxes)
    assert det.full_searches == 2 and det.roi_searches == 1
    det.reset()
    det.detect(renderer.render(right, t=0.06, frame_number=2)[0])
    assert det.full_searches == 3 and det.roi_searches == 1


def _frames(renderer: SceneRenderer, state: SceneState, start: int, n: int) -> list[np.ndarray]:
    return [renderer.render(state, t=(start + k) / 30.0, frame_number=start + k)[0] for k in range(n)]


def test_the_change_gate_skips_a_static_room_and_finds_a_face_walking_in_at_once(renderer: SceneRenderer) -> None:
    """An unchanged empty room is searched only every static_search_every-th frame; the frame in
    which a user appears far away (beyond the depth range: no body) is searched and the face found."""
    det = FaceDetector(FaceParams(change_gate=8.0, static_search_every=15, body_gate=False))
    for color in _frames(renderer, SceneState.absent(), 0, 30):
        assert det.detect(color) == []
    assert det.full_searches == 2 and det.gated_frames == 28  # frames 0 and 15
    state = SceneState.far(3.0)
    truth = renderer.face_box(state)
    assert truth is not None
    boxes = det.detect(_frames(renderer, state, 30, 1)[0])
    assert any(iou(b, truth) > 0.4 for b in boxes), (boxes, truth)
    assert det.full_searches == 3


def test_without_the_gates_every_face_less_frame_is_searched(renderer: SceneRenderer) -> None:
    det = FaceDetector(FaceParams(change_gate=0.0, body_gate=False))
    for color in _frames(renderer, SceneState.absent(), 0, 20):
        det.detect(color, body=True)
    assert det.full_searches == 20 and det.gated_frames == 0


def test_the_body_gate_skips_the_search_beside_a_torso_but_never_a_tracked_face(renderer: SceneRenderer) -> None:
    """With a torso seen and no face tracked, the band is searched every 15th frame only (the
    change gate off: the scene changes every frame here); a tracked face is still searched in its
    ROI every frame, torso or not; an untracked face beside a torso is found within 15 frames."""
    det = FaceDetector(FaceParams(change_gate=0.0, body_gate=True, static_search_every=15))
    for k in range(30):
        state = SceneState.near(0.5 + 0.01 * (k % 5))
        det.detect(renderer.render(state, t=k / 30.0, frame_number=k)[0], body=True)
    assert det.full_searches == 2 and det.gated_frames == 28
    # A face appears beside the torso: found by the next periodic search, then tracked each frame.
    found_at = None
    for k in range(30, 60):
        state = SceneState.far(2.4, lateral_m=0.02 * (k % 3))
        truth = renderer.face_box(state)
        assert truth is not None
        boxes = det.detect(renderer.render(state, t=k / 30.0, frame_number=k)[0], body=True)
        if found_at is None and any(iou(b, truth) > 0.4 for b in boxes):
            found_at = k
        elif found_at is not None:
            assert any(iou(b, truth) > 0.4 for b in boxes), (k, boxes, truth)
    assert found_at is not None and found_at - 30 < 15
    assert det.roi_searches >= 60 - found_at - 4


def test_a_face_that_appears_without_changing_the_image_waits_at_most_static_search_every(
    renderer: SceneRenderer,
) -> None:
    """The bound on the change gate's latency: with a threshold no change reaches, a face is still
    found by the periodic search, within static_search_every frames."""
    det = FaceDetector(FaceParams(change_gate=255.0, body_gate=False, static_search_every=10))
    det.detect(_frames(renderer, SceneState.absent(), 0, 1)[0])
    state = SceneState.far(2.6)
    truth = renderer.face_box(state)
    assert truth is not None
    hits = [any(iou(b, truth) > 0.4 for b in det.detect(c)) for c in _frames(renderer, state, 1, 12)]
    assert hits.index(True) == 9  # the 10th frame after the last search is searched
    assert all(hits[9:])


def _searches(det: FaceDetector) -> int:
    return det.full_searches + det.roi_searches


def test_a_still_tracked_face_is_held_with_its_boxes_and_searched_again_every_window(
    renderer: SceneRenderer,
) -> None:
    """The hold: a user standing still (the renderer's noise moves no cell by 8 levels) keeps the
    boxes of the last search, which stay on the face; never more than static_search_every - 1
    frames in a row go unsearched, and the band is still searched in full every
    full_search_every frames (a second face is found as soon as without the hold)."""
    det = FaceDetector(FaceParams(static_search_every=10, full_search_every=15))
    state = SceneState.far(2.4)
    truth = renderer.face_box(state)
    assert truth is not None
    unsearched_in_a_row, longest, full_at = 0, 0, []
    for k, color in enumerate(_frames(renderer, state, 0, 60)):
        before, full_before = _searches(det), det.full_searches
        boxes = det.detect(color)
        assert len(boxes) == 1 and iou(boxes[0], truth) > 0.5, (boxes, truth)
        unsearched_in_a_row = unsearched_in_a_row + 1 if _searches(det) == before else 0
        longest = max(longest, unsearched_in_a_row)
        if det.full_searches > full_before:
            full_at.append(k)
    assert det.held_frames >= 40
    assert longest == 9  # then the 10th frame is searched
    assert full_at == [0, 15, 30, 45]


def test_a_face_that_moves_is_searched_not_held(renderer: SceneRenderer) -> None:
    """A user stepping sideways changes the cells around their face every frame: each frame is
    searched, and the boxes follow the face."""
    det = FaceDetector()
    for k in range(20):
        state = SceneState.far(2.4, lateral_m=-0.4 + 0.04 * k)
        truth = renderer.face_box(state)
        assert truth is not None
        boxes = det.detect(renderer.render(state, t=k / 30.0, frame_number=k)[0])
        assert any(iou(b, truth) > 0.5 for b in boxes), (k, boxes, truth)
    assert det.held_frames == 0 and _searches(det) == 20


def test_without_the_hold_a_still_face_is_searched_in_its_roi_every_frame(renderer: SceneRenderer) -> None:
    det = FaceDetector(FaceParams(hold_unchanged=False))
    for color in _frames(renderer, SceneState.far(2.4), 0, 30):
        assert det.detect(color)
    assert det.held_frames == 0 and det.full_searches == 2 and det.roi_searches == 28


@pytest.mark.parametrize("kwargs", [{"change_gate": -1.0}, {"change_gate": 256.0}, {"change_cell_px": 0},
                                    {"track_scale": -1.0}, {"static_search_every": 0}])  # fmt: skip
def test_bad_gate_params(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        FaceParams(**kwargs)  # type: ignore[arg-type]
