"""Movement filter, change matrix and torso detector (paper, section 5.1)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dms.perception import BodyDetector, MovementFilter, MovementParams, TorsoDetector, TorsoParams, change_matrix
from dms.perception.body import grey_code
from mini_hw.errors import FrameError

H, W = 240, 320


def frame_with_box(x0: int, x1: int, y0: int = 60, y1: int = 200, z: int = 500, far: int = 0) -> np.ndarray:
    depth = np.full((H, W), far, np.uint16)
    depth[y0:y1, x0:x1] = z
    return depth


def test_grey_code_maps_range_onto_1_255_and_invalid_to_0() -> None:
    depth = np.array([[0, 200, 850, 1500, 5000]], np.uint16)
    grey = grey_code(depth, 200, 1500)
    assert grey.tolist() == [[0, 1, 128, 255, 255]]


def test_change_matrix_signs_follow_the_paper() -> None:
    row = np.array([[1400, 500, 510, 1400, 1390]], np.uint16)
    c = change_matrix(row, 300.0)
    # depth falls (closer) by > 0.3 m -> +1; rises by more -> -1; small steps -> 0.
    assert c.tolist() == [[1, 0, -1, 0]]


def test_invalid_pixels_count_as_far() -> None:
    row = np.array([[0, 500, 500, 0]], np.uint16)
    assert change_matrix(row, 300.0).tolist() == [[1, 0, -1]]


@settings(max_examples=60, deadline=None)
@given(x0=st.integers(1, 250), width=st.integers(1, 60), rows=st.integers(1, 20))
def test_a_span_is_a_candidate_iff_at_least_min_width(x0: int, width: int, rows: int) -> None:
    x1 = min(x0 + width, W - 1)
    depth = frame_with_box(x0, x1, 100, 100 + rows)
    torso = TorsoDetector(TorsoParams(min_width_px=30, min_rows=1))
    cand = torso.candidates(depth)
    real_width = x1 - x0
    if real_width >= 30:
        assert len(cand) == rows
        assert set(cand.starts.tolist()) == {x0} and set(cand.ends.tolist()) == {x1 - 1}
        assert set(cand.widths.tolist()) == {real_width}
    else:
        assert len(cand) == 0


def test_a_span_touching_the_image_border_has_no_fall_or_rise_there() -> None:
    depth = frame_with_box(0, 200)
    assert len(TorsoDetector(TorsoParams(min_rows=1)).candidates(depth)) == 0


def test_a_shallow_step_is_not_a_torso() -> None:
    depth = frame_with_box(50, 250, z=1200, far=1400)  # 0.2 m step < theta 0.3 m
    assert not TorsoDetector().detect(depth)
    depth = frame_with_box(50, 250, z=1000, far=1400)  # 0.4 m step
    assert TorsoDetector().detect(depth)


def test_min_rows_rejects_a_single_row() -> None:
    depth = frame_with_box(50, 250, 100, 101)
    assert not TorsoDetector(TorsoParams(min_rows=5)).detect(depth)
    assert TorsoDetector(TorsoParams(min_rows=1)).detect(depth)


def test_movement_filter_first_frame_is_all_null() -> None:
    f = MovementFilter()
    assert not f.apply(frame_with_box(50, 250)).any()


def test_static_objects_fade_after_mask_max_frames() -> None:
    params = MovementParams(mask_max=5)
    f = MovementFilter(params)
    f.apply(np.zeros((H, W), np.uint16))
    chair = frame_with_box(100, 200, z=1100)
    alive = [bool(f.apply(chair).any()) for _ in range(10)]
    # The chair appears (a change), stays for mask_max frames, then is nulled.
    assert alive == [True] * 5 + [False] * 5


def test_slow_drift_accumulates_against_the_last_movement_reference() -> None:
    drift = [frame_with_box(100, 200, z=600 + 10 * k) for k in range(12)]  # 10 mm per frame
    slow = MovementFilter(MovementParams(mask_max=3, reference="last_movement"))
    prev = MovementFilter(MovementParams(mask_max=3, reference="previous"))
    for f in (slow, prev):
        f.apply(drift[0])
    slow_alive = [bool(slow.apply(d).any()) for d in drift[1:]]
    prev_alive = [bool(prev.apply(d).any()) for d in drift[1:]]
    assert any(slow_alive[5:])  # 10 mm a frame crosses tau (~31 mm) every few frames
    assert not any(prev_alive)  # frame-to-frame steps never do


def test_body_detector_sees_a_moving_torso_and_forgets_a_still_one() -> None:
    body = BodyDetector(MovementParams(mask_max=4))
    assert not body.update(np.zeros((H, W), np.uint16))
    # Swaying toward and away from the camera by 6 cm: every torso point changes.
    results = [body.update(frame_with_box(100, 260, z=500 + (k % 2) * 60)) for k in range(6)]
    assert all(results)
    still = [body.update(frame_with_box(100, 260, z=500)) for _ in range(8)]
    assert still[0] and still[-1] is False


def test_sliding_sideways_keeps_only_the_edges_of_a_flat_surface() -> None:
    # The paper's filter compares each point with itself: a flat surface moving sideways only
    # changes at its edges, strips too narrow to be a torso once the interior has faded.
    body = BodyDetector(MovementParams(mask_max=4))
    body.update(np.zeros((H, W), np.uint16))
    results = [body.update(frame_with_box(100 + (k % 2) * 12, 260 + (k % 2) * 12)) for k in range(8)]
    assert results[:4] == [True] * 4 and not any(results[5:])


def test_out_of_range_depth_is_invalid() -> None:
    body = BodyDetector(MovementParams(mask_max=10))
    body.update(np.zeros((H, W), np.uint16))
    assert not body.update(frame_with_box(100, 260, z=1600))  # beyond 1.5 m
    assert not body.update(frame_with_box(100, 260, z=150))  # closer than 0.2 m


def test_low_confidence_pixels_are_invalid_when_asked() -> None:
    body = BodyDetector(MovementParams(min_confidence=150))
    body.update(np.zeros((H, W), np.uint16), np.zeros((H, W), np.uint16))
    assert not body.update(frame_with_box(100, 260), np.full((H, W), 100, np.uint16))
    assert body.update(frame_with_box(110, 270), np.full((H, W), 400, np.uint16))


def test_float_depth_with_nan_counts_nan_as_no_reading() -> None:
    body = BodyDetector()
    body.update(np.zeros((H, W), np.float32))
    depth = frame_with_box(100, 260).astype(np.float32)
    depth[:, 150] = np.nan
    depth[:, 151] = np.inf
    assert body.update(depth)  # the spans 100..149 (50 px) and 152..259 are candidates
    nan_frame = np.full((H, W), np.nan, np.float64)
    assert not body.update(nan_frame)


def test_int16_sdk_depth_with_negative_and_saturated_values() -> None:
    body = BodyDetector()
    depth = np.full((H, W), -1, np.int16)
    body.update(depth)
    depth[60:200, 100:260] = 500
    depth[0:10] = 32002  # saturated
    assert body.update(depth)


def test_all_invalid_frames_are_no_body() -> None:
    body = BodyDetector()
    for _ in range(3):
        assert not body.update(np.zeros((H, W), np.uint16))


@pytest.mark.parametrize(
    "bad",
    [np.zeros((H, W, 3), np.uint16), np.zeros((0, 5), np.uint16), np.zeros((H, W), bool), "depth", [[1, 2]]],
    ids=["3d", "empty", "bool", "str", "list"],
)
def test_malformed_depth_is_a_frame_error(bad: object) -> None:
    with pytest.raises(FrameError, match="depth"):
        BodyDetector().update(bad)


def test_a_shape_change_is_a_clear_error_until_reset() -> None:
    body = BodyDetector()
    body.update(np.zeros((H, W), np.uint16))
    with pytest.raises(FrameError, match="shape changed"):
        body.update(np.zeros((120, 160), np.uint16))
    body.reset()
    assert not body.update(np.zeros((120, 160), np.uint16))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(0, 3000), min_size=W * 2, max_size=W * 2), st.integers(0, 40))
def test_filter_output_is_a_subset_of_the_valid_input(values: list[int], tau: int) -> None:
    f = MovementFilter(MovementParams(tau_grey=tau, mask_max=3))
    rng = np.random.default_rng(len(values) + tau)
    base = np.array(values, np.uint16).reshape(2, W)
    for _ in range(4):
        frame = np.where((base >= 200) & (base <= 1500), base, 0).astype(np.uint16)
        frame = (frame + rng.integers(0, 60, frame.shape)).astype(np.uint16) * (frame > 0)
        out = f.apply(frame)
        assert out.dtype == np.uint16 and out.shape == frame.shape
        assert np.all((out == 0) | (out == frame))
        assert f.mask is not None and int(f.mask.max()) <= 3


@settings(max_examples=40, deadline=None)
@given(x0=st.integers(-100, 250), width=st.integers(30, 330))
def test_far_beyond_border_finds_torsos_cut_by_the_image_edge(x0: int, width: int) -> None:
    a, b = max(x0, 0), min(x0 + width, W)
    if b - a < 30:
        return
    depth = frame_with_box(a, b)
    strict = TorsoDetector(TorsoParams(min_rows=1))
    padded = TorsoDetector(TorsoParams(min_rows=1, far_beyond_border=True))
    cut = a == 0 or b == W
    assert strict.detect(depth) is not cut
    cand = padded.candidates(depth)
    assert len(cand) == 140
    assert set(cand.starts.tolist()) == {a} and set(cand.ends.tolist()) == {b - 1}


def test_padded_change_matrix_shape() -> None:
    depth = frame_with_box(0, W)
    c = change_matrix(depth, 300.0, far_beyond_border=True)
    assert c.shape == (H, W + 1)
    assert c[100, 0] == 1 and c[100, -1] == -1 and c[0, 0] == 0
