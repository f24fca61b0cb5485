"""The binary layout of a camera frame on ``mini/<robot>/camera/frame`` (docs/remote.md).

A 48-byte little-endian header, then the colour image (raw BGR rows, or one JPEG), then depth and
confidence as raw ``uint16`` little-endian rows::

    offset size field
    0      4    magic b"MRGB"
    4      1    version (1)
    5      1    colour encoding: 0 raw BGR8, 1 JPEG
    6      2    reserved (0)
    8      8    frame_number (u64)
    16     8    timestamp (f64, seconds on the robot's clock)
    24     2+2  colour width, height (u16)
    28     2+2  depth width, height (u16)
    32     4    colour byte count (u32)
    36     4    depth byte count (u32)
    40     4    confidence byte count (u32)
    44     4    reserved (0)

JSON would triple the size of a frame; this layout is read with one ``struct.unpack`` and two
``numpy.frombuffer`` calls from any language. Depth is never JPEG-compressed (lossy millimetres
would be wrong millimetres).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from mini_hw.devices import RGBDFrame
from mini_hw.errors import FrameError

MAGIC = b"MRGB"
VERSION = 1
HEADER = struct.Struct("<4sBBHQdHHHHIIII")
ENCODINGS = {"raw": 0, "jpeg": 1}
MAX_SIDE = 4096
Encoding = Literal["raw", "jpeg"]


@dataclass(frozen=True)
class FrameHeader:
    encoding: int
    frame_number: int
    timestamp: float
    color_size: tuple[int, int]
    depth_size: tuple[int, int]


def encode_frame(frame: RGBDFrame, encoding: Encoding = "raw", jpeg_quality: int = 85) -> bytes:
    """The wire bytes of ``frame``."""
    color = np.ascontiguousarray(frame.color)
    if encoding == "jpeg":
        ok, buf = cv2.imencode(".jpg", color, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        if not ok:
            raise FrameError("camera", "JPEG encoding failed")
        color_bytes = buf.tobytes()
    else:
        color_bytes = color.tobytes()
    depth = np.ascontiguousarray(frame.depth, dtype="<u2").tobytes()
    confidence = np.ascontiguousarray(frame.confidence, dtype="<u2").tobytes()
    ch, cw = frame.color.shape[:2]
    dh, dw = frame.depth.shape
    header = HEADER.pack(
        MAGIC, VERSION, ENCODINGS[encoding], 0, frame.frame_number, frame.timestamp,
        cw, ch, dw, dh, len(color_bytes), len(depth), len(confidence), 0,
    )
    return b"".join((header, color_bytes, depth, confidence))


def read_header(data: bytes, device: str = "camera") -> FrameHeader:
    """Check and unpack the header; raise :class:`FrameError` naming what is wrong."""
    if len(data) < HEADER.size:
        raise FrameError(device, f"frame of {len(data)} bytes is shorter than its {HEADER.size}-byte header")
    magic, version, enc, _, number, stamp, cw, ch, dw, dh, nc, nd, nq, _ = HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION:
        raise FrameError(device, f"not a version-{VERSION} frame (magic {magic!r}, version {version})")
    if enc not in ENCODINGS.values():
        raise FrameError(device, f"unknown colour encoding {enc}")
    if not (0 < cw <= MAX_SIDE and 0 < ch <= MAX_SIDE and 0 < dw <= MAX_SIDE and 0 < dh <= MAX_SIDE):
        raise FrameError(device, f"frame sizes {cw}x{ch} / {dw}x{dh} out of range")
    if not np.isfinite(stamp):
        raise FrameError(device, "frame timestamp is not finite")
    if nd != dw * dh * 2 or nq != dw * dh * 2 or (enc == 0 and nc != cw * ch * 3):
        raise FrameError(device, "frame byte counts do not match its sizes")
    if HEADER.size + nc + nd + nq != len(data):
        raise FrameError(device, f"frame has {len(data)} bytes, its header announces {HEADER.size + nc + nd + nq}")
    return FrameHeader(enc, number, stamp, (cw, ch), (dw, dh))


def decode_frame(data: bytes, device: str = "camera", timestamp: float | None = None) -> RGBDFrame:
    """The frame in ``data``; ``timestamp`` replaces the robot's (already mapped to the local clock)."""
    h = read_header(data, device)
    cw, ch = h.color_size
    dw, dh = h.depth_size
    _, _, _, _, _, _, _, _, _, _, nc, nd, _, _ = HEADER.unpack_from(data)
    start = HEADER.size
    color_bytes = memoryview(data)[start : start + nc]
    if h.encoding == ENCODINGS["jpeg"]:
        color = cv2.imdecode(np.frombuffer(color_bytes, np.uint8), cv2.IMREAD_COLOR)
        if color is None or color.shape != (ch, cw, 3):
            raise FrameError(device, f"JPEG colour image does not decode to {cw}x{ch}")
    else:
        color = np.frombuffer(color_bytes, np.uint8).reshape(ch, cw, 3)
    depth = np.frombuffer(data, "<u2", dw * dh, start + nc).reshape(dh, dw).astype(np.uint16)
    confidence = np.frombuffer(data, "<u2", dw * dh, start + nc + nd).reshape(dh, dw).astype(np.uint16)
    stamp = h.timestamp if timestamp is None else timestamp
    return RGBDFrame(color.astype(np.uint8, copy=False), depth, confidence, stamp, h.frame_number)
