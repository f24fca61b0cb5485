"""CDR of the robot's high-rate messages, written into reused buffers instead of by rosbags.

rosbags (:mod:`mini_hw.ros2.typesupport`) serialises any message, but for each one it sizes the
message field by field, allocates a fresh zeroed buffer and copies every field into it. That is
nothing for a ``/say``; for the camera it is a new 2.7 MB buffer 15 times a second (its pages
faulted in and zeroed by the kernel, then the pixels copied in), and for ``/joint_states`` the
generic walk over a message object 100 times a second. No maintained library writes CDR into a
caller's buffer, so the three messages that go out at those rates are written here by hand:

- :class:`ImageCdr`: ``sensor_msgs/msg/Image``: the few bytes before the pixels packed, then one
  copy of the pixels, into a buffer kept while the image's size stays;
- :class:`JointStateCdr`: ``sensor_msgs/msg/JointState`` of a fixed list of joints with positions
  only: a template whose stamp and position values are overwritten in place;
- :class:`StampedCdr`: any message whose first field is a ``std_msgs/Header`` and whose other
  fields do not change (``camera_info``): rosbags' CDR once, then only the stamp overwritten.

The bytes are exactly rosbags' (and so rmw_zenoh's / Fast-CDR's): little-endian CDR with the
4-byte encapsulation header ``00 01 00 00``, each primitive aligned to its size counted from the
end of that header, strings as a uint32 length that counts a terminating NUL, sequences as a
uint32 count then the elements (aligned only if there is one). ``tests/ros2/test_cdr.py`` checks
them byte for byte against rosbags over generated sizes, strings and values.

Each ``write`` returns the writer's own ``bytearray``, valid until the next ``write``: hand it
straight to :meth:`mini_hw.ros2.node.Publisher.publish_cdr` (Zenoh copies a payload into its own
buffer before ``put`` returns), and do not keep it. A writer is used by one thread at a time.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

ENCAPSULATION = b"\x00\x01\x00\x00"
"""CDR, little-endian (rosbags' and Fast-CDR's ``CDR_LE``), no options."""
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
STAMP_OFFSET = len(ENCAPSULATION)
"""Where a message that starts with a ``std_msgs/Header`` has its stamp (``int32 sec``, ``uint32 nanosec``)."""


def stamp_parts(t: float) -> tuple[int, int]:
    """``(sec, nanosec)`` of a ``builtin_interfaces/Time`` at ``t`` seconds (negative times clamp to 0)."""
    ns = max(0, round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


class _Writer:
    """Little-endian CDR into a growing ``bytearray`` (the small parts of a message)."""

    def __init__(self) -> None:
        self.out = bytearray(ENCAPSULATION)

    def align(self, size: int) -> None:
        self.out += bytes(-(len(self.out) - len(ENCAPSULATION)) % size)

    def u32(self, value: int) -> None:
        self.align(4)
        self.out += _U32.pack(value)

    def u8(self, value: int) -> None:
        self.out.append(value)

    def stamp(self, sec: int, nanosec: int) -> None:
        self.align(4)
        self.out += _STAMP.pack(sec, nanosec)

    def string(self, text: str) -> None:
        data = text.encode("utf-8")
        self.u32(len(data) + 1)
        self.out += data
        self.out.append(0)


class ImageCdr:
    """``sensor_msgs/msg/Image`` CDR into one buffer, kept while the message's size stays."""

    def __init__(self) -> None:
        self._buffer = bytearray()

    def write(self, sec: int, nanosec: int, frame_id: str, height: int, width: int, encoding: str, step: int,
              data: Any, is_bigendian: int = 0) -> bytearray:  # fmt: skip
        """The CDR of the image; ``data`` is its pixel bytes: any C-contiguous buffer (a numpy
        array is not copied first), whose bytes go in as they are."""
        view = memoryview(data)
        if not view.c_contiguous:
            raise ValueError("the image's bytes must be C-contiguous")
        pixels = view.cast("B") if view.nbytes else memoryview(b"")
        head = _Writer()
        head.stamp(sec, nanosec)
        head.string(frame_id)
        head.u32(height)
        head.u32(width)
        head.string(encoding)
        head.u8(is_bigendian)
        head.u32(step)
        head.u32(pixels.nbytes)
        n = len(head.out)
        if len(self._buffer) != n + pixels.nbytes:
            self._buffer = bytearray(n + pixels.nbytes)
        self._buffer[:n] = head.out
        self._buffer[n:] = pixels  # the one copy of the pixels (same length: a memcpy)
        return self._buffer


class JointStateCdr:
    """``sensor_msgs/msg/JointState`` of the joints ``names`` with positions only (velocity and
    effort empty), as a template: :meth:`write` overwrites the stamp and the positions."""

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self.names = tuple(names)
        self.frame_id = frame_id
        w = _Writer()
        w.stamp(0, 0)
        w.string(frame_id)
        w.u32(len(self.names))
        for name in self.names:
            w.string(name)
        w.u32(len(self.names))
        if self.names:
            w.align(8)
        offset = len(w.out)
        w.out += bytes(8 * len(self.names))
        w.u32(0)  # velocity
        w.u32(0)  # effort
        self._buffer = w.out
        self._position = np.frombuffer(self._buffer, dtype="<f8", count=len(self.names), offset=offset)

    def write(self, sec: int, nanosec: int, position: npt.ArrayLike) -> bytearray:
        """The CDR with this stamp and these positions (radians, in the order of ``names``)."""
        values = np.asarray(position, dtype=np.float64)
        if values.shape != self._position.shape:
            raise ValueError(f"{len(self.names)} joints but {values.size} positions")
        _STAMP.pack_into(self._buffer, STAMP_OFFSET, sec, nanosec)
        self._position[:] = values
        return self._buffer


class StampedCdr:
    """The CDR ``cdr`` of a message that starts with a ``std_msgs/Header``, restamped in place."""

    def __init__(self, cdr: bytes | bytearray | memoryview) -> None:
        if bytes(cdr[: len(ENCAPSULATION)]) != ENCAPSULATION or len(cdr) < STAMP_OFFSET + _STAMP.size:
            raise ValueError("not the little-endian CDR of a message with a header")
        self._buffer = bytearray(cdr)

    def write(self, sec: int, nanosec: int) -> bytearray:
        _STAMP.pack_into(self._buffer, STAMP_OFFSET, sec, nanosec)
        return self._buffer
