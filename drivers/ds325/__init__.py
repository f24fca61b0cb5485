"""The SoftKinetic DepthSense 325 over the kernel's own UVC driver: no vendor SDK.

The DS325 (USB ``2113:0145``) shows up as two V4L2 capture nodes: colour (YUYV or MJPG,
1280x720 at 30 fps) and depth/IR, advertised as YUYV 640x240 at 60 fps. A depth/IR frame is not
YUYV: its 240 rows of 1280 bytes are 32-byte blocks, each carrying 8 output pixels as 8
``(ir, flag1)`` byte pairs followed by 8 ``(depth, flag2)`` byte pairs. :func:`unpack` turns one
such frame into a depth *code* and an IR image. Codes are range-band codes, not millimetres
(as documented by the Apache-2.0 projects SIProp/openni2ds325 and
AdamPoloha/SoftKinetic-DS325_Python3-only; the code below is this project's own):

- ``flag1 == 0x00, flag2 == 0x00``: beyond the long range, ``0x0F00 | depth``;
- ``flag1 == 0xFF, flag2 == 0x00``: long range, ``0x0700 | depth`` (``0x07FF`` from depth 0xF0 on);
- ``flag1 == 0xFF, flag2 == 0xFF``: middle range, ``0x0300..0x0600 | depth`` by quarter of depth;
- ``flag1 == 0x00, flag2 == 0xFF, depth >= 0xF0``: out of range, ``0x0E00 | depth``;
- otherwise ``flag1 < 8``: short range, ``0x0200`` (flag1 <= 4) or ``0x0100`` (flag1 5..7, less 4)
  ``| (255 - 255 * (depth + 255 * flag1) // 1023) & 0xFF``;
- otherwise (``flag1 >= 8``): too close, ``depth`` alone.

Codes ``0x0100..0x07FF`` are readings; how they map to millimetres is not published, so the
driver converts them through a lookup table measured by ``mini camera calibrate``
(:mod:`drivers.ds325.depth`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

USB_VENDOR_ID = 0x2113
USB_PRODUCT_ID = 0x0145
RAW_SHAPE = (240, 1280)
"""One depth/IR frame as the V4L2 node delivers it: 640x240 "YUYV", 2 bytes a pixel."""
DEPTH_SHAPE = (240, 320)
FIRST_READING_CODE = 0x0100
LAST_READING_CODE = 0x07FF

# flag1 matters only as: its value when < 8, ">= 8 but not 0xFF", or 0xFF; flag2 only as 0x00,
# 0xFF or anything else. Those classes index a small table of every code (15 KiB, in L1 cache);
# a second table maps the 16-bit (flag1, flag2) key straight to the class's offset in the first.
_FLAG1_CLASSES = 10  # 0..7 = the value, 8 = 0x08..0xFE, 9 = 0xFF
_FLAG2_CLASSES = 3  # 0 = 0x00, 1 = 0xFF, 2 = anything else


def _code_table() -> npt.NDArray[np.uint16]:
    """The code of every (flag2 class, flag1 class, depth byte), from the rules in the docstring."""
    f2c, f1c, dep = np.meshgrid(np.arange(_FLAG2_CLASSES), np.arange(_FLAG1_CLASSES), np.arange(256), indexing="ij")
    flag1 = np.where(f1c == 9, 0xFF, f1c)  # a representative of each class
    flag2 = np.choose(f2c, [0x00, 0xFF, 0x01])
    f1_short = np.where(flag1 <= 4, flag1, flag1 - 4)
    short = (255 - (255 * (dep + 255 * f1_short)) // 0x3FF) & 0xFF
    mid_band = np.select([dep > 0xC0, dep > 0x80, dep > 0x40], [0x0600, 0x0500, 0x0400], 0x0300)
    code = np.select(
        [
            (flag1 == 0x00) & (flag2 == 0x00),
            (flag1 == 0xFF) & (flag2 == 0x00),
            (flag1 == 0xFF) & (flag2 == 0xFF),
            (flag1 == 0x00) & (flag2 == 0xFF) & (dep >= 0xF0),
            flag1 < 8,
        ],
        [
            0x0F00 | dep,
            np.where(dep < 0xF0, 0x0700 | dep, 0x07FF),
            mid_band | dep,
            0x0E00 | dep,
            np.where(flag1 <= 4, 0x0200, 0x0100) | short,
        ],
        dep,
    )
    return code.astype(np.uint16).reshape(-1)


def _class_offsets() -> npt.NDArray[np.uint16]:
    """``flag1 | flag2 << 8`` -> the offset of its (flag2 class, flag1 class) row in :data:`_CODES`."""
    key = np.arange(65536)
    flag1, flag2 = key & 0xFF, key >> 8
    f1c = np.where(flag1 == 0xFF, 9, np.minimum(flag1, 8))
    f2c = np.where(flag2 == 0x00, 0, np.where(flag2 == 0xFF, 1, 2))
    return ((f2c * _FLAG1_CLASSES + f1c) * 256).astype(np.uint16)


_CODES = _code_table()
_CLASS_OFFSETS = _class_offsets()


def unpack(raw: npt.NDArray[np.uint8]) -> tuple[npt.NDArray[np.uint16], npt.NDArray[np.uint8]]:
    """One raw depth/IR frame (240x1280 ``uint8``) -> ``(depth_code uint16 240x320, ir uint8 240x320)``.

    Pure and vectorised (a few array operations and one lookup in a 7680-entry table).
    Raises :class:`ValueError` for a buffer of another shape or type.
    """
    if not isinstance(raw, np.ndarray) or raw.dtype != np.uint8 or raw.shape != RAW_SHAPE:
        shape = getattr(raw, "shape", None)
        dtype = getattr(raw, "dtype", type(raw).__name__)
        raise ValueError(f"a DS325 depth/IR frame is {RAW_SHAPE} uint8, got {shape} {dtype}")
    # Little-endian 16-bit words: the low byte is the value (ir or depth), the high byte its flag.
    words = np.ascontiguousarray(raw).view("<u2").reshape(-1, 2, 8)
    ir_words, depth_words = words[:, 0, :], words[:, 1, :]
    key = ir_words >> 8  # flag1
    key |= depth_words & 0xFF00  # flag2 << 8
    index = _CLASS_OFFSETS.take(key)
    index += depth_words & 0xFF
    depth_code = _CODES.take(index).reshape(DEPTH_SHAPE)
    ir = (ir_words & 0xFF).astype(np.uint8).reshape(DEPTH_SHAPE)
    return depth_code, ir
