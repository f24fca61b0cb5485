"""The 15-frame vote between body and face detections (section 5.3)."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dms.perception import FusionWindow
from dms.user_position import Detection


def reference(frames: list[tuple[bool, bool]], size: int) -> list[Detection]:
    """The paper's rules, written out with exact fractions over the last ``size`` frames."""
    out, previous = [], Detection.NONE
    for i in range(len(frames)):
        window = frames[max(0, i + 1 - size) : i + 1]
        b = sum(f[0] for f in window)
        f = sum(f[1] for f in window)
        third, two_thirds = Fraction(size, 3), Fraction(2 * size, 3)
        if b > two_thirds and f < third:
            previous = Detection.NEAR
        elif f > two_thirds and b < third:
            previous = Detection.FAR
        elif b < third and f < third:
            previous = Detection.NONE
        out.append(previous)
    return out


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.booleans()), max_size=80), st.integers(1, 20))
def test_matches_the_rules(frames: list[tuple[bool, bool]], size: int) -> None:
    window = FusionWindow(size)
    got = [window.push(b, f) for b, f in frames]
    assert got == reference(frames, size)
    assert len(window) == min(len(frames), size)
    assert window.bodies == sum(b for b, _ in frames[-size:]) if frames else window.bodies == 0


def test_near_needs_more_than_ten_of_fifteen_bodies() -> None:
    w = FusionWindow(15)
    results = [w.push(True, False) for _ in range(11)]
    assert results[9] is Detection.NONE  # 10 bodies: not > 2/3 of 15
    assert results[10] is Detection.NEAR


def test_ambiguous_counts_keep_the_previous_answer() -> None:
    w = FusionWindow(15)
    for _ in range(15):
        w.push(False, True)
    assert w.detection is Detection.FAR
    for _ in range(6):  # 6 bodies and 9 faces: neither rule applies
        w.push(True, False)
    assert w.detection is Detection.FAR
    w.reset()
    assert w.detection is Detection.NONE and len(w) == 0


def test_window_size_must_be_positive() -> None:
    with pytest.raises(ValueError):
        FusionWindow(0)
