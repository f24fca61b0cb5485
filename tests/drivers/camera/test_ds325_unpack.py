"""``unpack`` against a plain transcription of the documented decoding, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from drivers.ds325 import RAW_SHAPE, unpack
from hal_fakes.emulators.ds325 import pack_bytes


def reference_code(flag1: int, flag2: int, dep: int) -> int:
    """The decoding rules as written in the reference drivers, one pixel at a time."""
    if flag1 == 0x00 and flag2 == 0x00:
        return 0x0F00 | dep
    if flag1 == 0xFF and flag2 == 0x00:
        return 0x0700 | dep if dep < 0xF0 else 0x07FF
    if flag1 == 0xFF and flag2 == 0xFF:
        if dep > 0xC0:
            return 0x0600 | dep
        if dep > 0x80:
            return 0x0500 | dep
        if dep > 0x40:
            return 0x0400 | dep
        return 0x0300 | dep
    if flag1 == 0x00 and flag2 == 0xFF and dep >= 0xF0:
        return 0x0E00 | dep
    if flag1 < 8:
        f = flag1 if flag1 <= 4 else flag1 - 4
        value = (255 - (255 * (dep + 255 * f)) // 0x3FF) & 0xFF
        return (0x0200 if flag1 <= 4 else 0x0100) | value
    return dep


def planes(raw: np.ndarray) -> tuple[np.ndarray, ...]:
    """ir, flag1, dep, flag2 of every output pixel, read straight from the byte offsets."""
    flat = raw.reshape(-1)
    block, pixel = np.divmod(np.arange(240 * 320), 8)
    base = block * 32 + pixel * 2
    return flat[base], flat[base + 1], flat[base + 16], flat[base + 17]


def test_every_flag_class_and_depth_byte_decodes_as_documented() -> None:
    flag1_values = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 0x7F, 0xFE, 0xFF]
    flag2_values = [0x00, 0x01, 0x80, 0xFE, 0xFF]
    combos = [(f1, f2, d) for f1 in flag1_values for f2 in flag2_values for d in range(256)]
    n = 240 * 320
    rng = np.random.default_rng(1)
    for start in range(0, len(combos), n):
        chunk = combos[start : start + n]
        chunk += [chunk[-1]] * (n - len(chunk))
        f1, f2, dep = (np.array(c, np.uint8).reshape(240, 320) for c in zip(*chunk, strict=True))
        ir = rng.integers(0, 256, (240, 320), dtype=np.uint8)
        codes, ir_out = unpack(pack_bytes(ir, f1, dep, f2))
        expected = np.array([reference_code(*c) for c in chunk], np.uint16).reshape(240, 320)
        np.testing.assert_array_equal(codes, expected)
        np.testing.assert_array_equal(ir_out, ir)


@settings(max_examples=25, deadline=None)
@given(
    arrays(np.uint8, RAW_SHAPE, elements=st.sampled_from([0, 1, 4, 5, 7, 8, 0x40, 0x41, 0xC1, 0xEF, 0xF0, 0xFE, 0xFF]))
)
def test_random_frames_match_the_reference(raw: np.ndarray) -> None:
    codes, ir = unpack(raw)
    ir_ref, f1, dep, f2 = planes(raw)
    expected = np.array([reference_code(int(a), int(b), int(c)) for a, b, c in zip(f1, f2, dep, strict=True)])
    np.testing.assert_array_equal(codes.reshape(-1), expected)
    np.testing.assert_array_equal(ir.reshape(-1), ir_ref)
    assert codes.dtype == np.uint16 and ir.dtype == np.uint8 and codes.shape == ir.shape == (240, 320)


@pytest.mark.parametrize("bad", [np.zeros((240, 640, 2), np.uint8), np.zeros((240, 1280), np.uint16), b"\0" * 307200])
def test_other_buffers_are_refused_with_one_clear_message(bad: object) -> None:
    with pytest.raises(ValueError, match=r"DS325 depth/IR frame is \(240, 1280\) uint8"):
        unpack(bad)  # type: ignore[arg-type]


def test_a_non_contiguous_view_decodes_like_its_copy() -> None:
    big = np.random.default_rng(2).integers(0, 256, (480, 1280), dtype=np.uint8)
    view = big[::2]
    np.testing.assert_array_equal(unpack(view)[0], unpack(np.ascontiguousarray(view))[0])
