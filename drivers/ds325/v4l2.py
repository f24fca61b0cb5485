"""The few V4L2 and UVC kernel structures the DS325 driver needs, and the transport that carries them.

Written by hand with :mod:`ctypes` because no maintained Python binding covers both halves:
``linuxpy`` wraps V4L2 capture but not the UVC driver's extension-unit ioctl
(``UVCIOC_CTRL_QUERY``), which is what starts the DS325's depth sensor. The layouts are those of
``<linux/videodev2.h>`` and ``<linux/uvcvideo.h>`` on 64-bit Linux; the request numbers are
computed from the structure sizes like the kernel's ``_IOWR`` macros, and a test pins them to the
kernel's values.

Every system call of the driver goes through one :class:`V4l2Transport`: :class:`LinuxTransport`
makes the real calls (``open``, ``ioctl``, ``mmap``, ``select``), and the DS325 emulator
(:mod:`hal_fakes.emulators.ds325`) answers the same calls the way the camera does.
"""

from __future__ import annotations

import ctypes
import errno
import mmap
import os
import select
import time
from pathlib import Path
from typing import Protocol

# -- request numbers (asm-generic/ioctl.h) ----------------------------------------------------
_IOC_WRITE = 1
_IOC_READ = 2


def _ioc(direction: int, kind: str, number: int, size: int) -> int:
    return (direction << 30) | (size << 16) | (ord(kind) << 8) | number


def _iowr(kind: str, number: int, struct: type) -> int:
    return _ioc(_IOC_READ | _IOC_WRITE, kind, number, ctypes.sizeof(struct))


def _ior(kind: str, number: int, struct: type) -> int:
    return _ioc(_IOC_READ, kind, number, ctypes.sizeof(struct))


def _iow(kind: str, number: int, struct: type) -> int:
    return _ioc(_IOC_WRITE, kind, number, ctypes.sizeof(struct))


def fourcc(code: str) -> int:
    """The V4L2 pixel-format number of a four-character code such as ``"YUYV"``."""
    a, b, c, d = (ord(ch) for ch in code)
    return a | (b << 8) | (c << 16) | (d << 24)


PIX_FMT_YUYV = fourcc("YUYV")
PIX_FMT_MJPEG = fourcc("MJPG")

BUF_TYPE_VIDEO_CAPTURE = 1
MEMORY_MMAP = 1
FIELD_NONE = 1
FRMSIZE_TYPE_DISCRETE = 1
CAP_VIDEO_CAPTURE = 0x00000001
CAP_META_CAPTURE = 0x00800000
CAP_STREAMING = 0x04000000
CAP_DEVICE_CAPS = 0x80000000
BUF_FLAG_ERROR = 0x00000040

UVC_SET_CUR = 0x01
UVC_GET_CUR = 0x81


# -- structures (videodev2.h) -----------------------------------------------------------------
class Capability(ctypes.Structure):
    _fields_ = [
        ("driver", ctypes.c_char * 16),
        ("card", ctypes.c_char * 32),
        ("bus_info", ctypes.c_char * 32),
        ("version", ctypes.c_uint32),
        ("capabilities", ctypes.c_uint32),
        ("device_caps", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32 * 3),
    ]


class PixFormat(ctypes.Structure):
    _fields_ = [
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
        ("pixelformat", ctypes.c_uint32),
        ("field", ctypes.c_uint32),
        ("bytesperline", ctypes.c_uint32),
        ("sizeimage", ctypes.c_uint32),
        ("colorspace", ctypes.c_uint32),
        ("priv", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("ycbcr_enc", ctypes.c_uint32),
        ("quantization", ctypes.c_uint32),
        ("xfer_func", ctypes.c_uint32),
    ]


class _FormatUnion(ctypes.Union):
    # The kernel's union also holds struct v4l2_window, whose pointers align it to 8 bytes.
    _fields_ = [("pix", PixFormat), ("raw_data", ctypes.c_uint8 * 200), ("_align", ctypes.c_uint64)]


class Format(ctypes.Structure):
    _fields_ = [("type", ctypes.c_uint32), ("fmt", _FormatUnion)]


class Fract(ctypes.Structure):
    _fields_ = [("numerator", ctypes.c_uint32), ("denominator", ctypes.c_uint32)]


class CaptureParm(ctypes.Structure):
    _fields_ = [
        ("capability", ctypes.c_uint32),
        ("capturemode", ctypes.c_uint32),
        ("timeperframe", Fract),
        ("extendedmode", ctypes.c_uint32),
        ("readbuffers", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32 * 4),
    ]


class _ParmUnion(ctypes.Union):
    _fields_ = [("capture", CaptureParm), ("raw_data", ctypes.c_uint8 * 200)]


class StreamParm(ctypes.Structure):
    _fields_ = [("type", ctypes.c_uint32), ("parm", _ParmUnion)]


class FrmSizeDiscrete(ctypes.Structure):
    _fields_ = [("width", ctypes.c_uint32), ("height", ctypes.c_uint32)]


class _FrmSizeUnion(ctypes.Union):
    _fields_ = [("discrete", FrmSizeDiscrete), ("stepwise", ctypes.c_uint32 * 6)]


class FrmSizeEnum(ctypes.Structure):
    _fields_ = [
        ("index", ctypes.c_uint32),
        ("pixel_format", ctypes.c_uint32),
        ("type", ctypes.c_uint32),
        ("size", _FrmSizeUnion),
        ("reserved", ctypes.c_uint32 * 2),
    ]


class RequestBuffers(ctypes.Structure):
    _fields_ = [
        ("count", ctypes.c_uint32),
        ("type", ctypes.c_uint32),
        ("memory", ctypes.c_uint32),
        ("capabilities", ctypes.c_uint32),
        ("flags", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 3),
    ]


class TimeVal(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_usec", ctypes.c_long)]


class TimeCode(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("frames", ctypes.c_uint8),
        ("seconds", ctypes.c_uint8),
        ("minutes", ctypes.c_uint8),
        ("hours", ctypes.c_uint8),
        ("userbits", ctypes.c_uint8 * 4),
    ]


class _BufferM(ctypes.Union):
    _fields_ = [("offset", ctypes.c_uint32), ("userptr", ctypes.c_ulong), ("fd", ctypes.c_int32)]


class Buffer(ctypes.Structure):
    _fields_ = [
        ("index", ctypes.c_uint32),
        ("type", ctypes.c_uint32),
        ("bytesused", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("field", ctypes.c_uint32),
        ("timestamp", TimeVal),
        ("timecode", TimeCode),
        ("sequence", ctypes.c_uint32),
        ("memory", ctypes.c_uint32),
        ("m", _BufferM),
        ("length", ctypes.c_uint32),
        ("reserved2", ctypes.c_uint32),
        ("request_fd", ctypes.c_int32),
    ]


class XuControlQuery(ctypes.Structure):
    """``struct uvc_xu_control_query``: one GET/SET on an extension unit's control."""

    _fields_ = [
        ("unit", ctypes.c_uint8),
        ("selector", ctypes.c_uint8),
        ("query", ctypes.c_uint8),
        ("size", ctypes.c_uint16),
        ("data", ctypes.POINTER(ctypes.c_uint8)),
    ]


VIDIOC_QUERYCAP = _ior("V", 0, Capability)
VIDIOC_S_FMT = _iowr("V", 5, Format)
VIDIOC_REQBUFS = _iowr("V", 8, RequestBuffers)
VIDIOC_QUERYBUF = _iowr("V", 9, Buffer)
VIDIOC_QBUF = _iowr("V", 15, Buffer)
VIDIOC_DQBUF = _iowr("V", 17, Buffer)
VIDIOC_STREAMON = _iow("V", 18, ctypes.c_int)
VIDIOC_STREAMOFF = _iow("V", 19, ctypes.c_int)
VIDIOC_S_PARM = _iowr("V", 22, StreamParm)
VIDIOC_ENUM_FRAMESIZES = _iowr("V", 74, FrmSizeEnum)
UVCIOC_CTRL_QUERY = _iowr("u", 0x21, XuControlQuery)

REQUEST_NAMES = {
    VIDIOC_QUERYCAP: "VIDIOC_QUERYCAP",
    VIDIOC_S_FMT: "VIDIOC_S_FMT",
    VIDIOC_REQBUFS: "VIDIOC_REQBUFS",
    VIDIOC_QUERYBUF: "VIDIOC_QUERYBUF",
    VIDIOC_QBUF: "VIDIOC_QBUF",
    VIDIOC_DQBUF: "VIDIOC_DQBUF",
    VIDIOC_STREAMON: "VIDIOC_STREAMON",
    VIDIOC_STREAMOFF: "VIDIOC_STREAMOFF",
    VIDIOC_S_PARM: "VIDIOC_S_PARM",
    VIDIOC_ENUM_FRAMESIZES: "VIDIOC_ENUM_FRAMESIZES",
    UVCIOC_CTRL_QUERY: "UVCIOC_CTRL_QUERY",
}
"""Request number -> the kernel's name, for error messages and the emulator's call log."""

IoctlArg = ctypes.Structure | ctypes.c_int


class MappedBuffer(Protocol):
    """What ``mmap`` returns: a writable byte buffer that can be released."""

    def close(self) -> None: ...

    def __len__(self) -> int: ...


class V4l2Transport(Protocol):
    """Every system call the DS325 driver makes. ``ioctl`` fills ``arg`` in place and raises
    :class:`OSError` with the kernel's errno, as :func:`fcntl.ioctl` does."""

    sysfs_root: Path
    """Where sysfs is mounted (``/sys``); the device is found by its USB id under it."""

    def open(self, path: str) -> int: ...

    def close(self, fd: int) -> None: ...

    def ioctl(self, fd: int, request: int, arg: IoctlArg) -> None: ...

    def mmap(self, fd: int, length: int, offset: int) -> MappedBuffer: ...

    def wait_readable(self, fd: int, timeout: float) -> bool:
        """Whether a buffer can be dequeued within ``timeout`` seconds."""
        ...

    def monotonic(self) -> float:
        """Now on the clock of the buffers' timestamps (CLOCK_MONOTONIC for the UVC driver)."""
        ...


class LinuxTransport:
    """The real system calls."""

    def __init__(self, sysfs_root: str | Path = "/sys") -> None:
        self.sysfs_root = Path(sysfs_root)

    def open(self, path: str) -> int:
        return os.open(path, os.O_RDWR | os.O_NONBLOCK)

    def close(self, fd: int) -> None:
        os.close(fd)

    def ioctl(self, fd: int, request: int, arg: IoctlArg) -> None:
        import fcntl

        while True:
            try:
                fcntl.ioctl(fd, request, arg)
                return
            except InterruptedError:
                continue

    def mmap(self, fd: int, length: int, offset: int) -> MappedBuffer:
        return mmap.mmap(fd, length, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE, offset=offset)

    def wait_readable(self, fd: int, timeout: float) -> bool:
        readable, _, _ = select.select([fd], [], [], max(0.0, timeout))
        return bool(readable)

    def monotonic(self) -> float:
        return time.monotonic()


def errno_name(exc: OSError) -> str:
    """``"EBUSY (Device or resource busy)"`` for an OSError from a system call, with the
    transport's own words after it when they say more than the errno (``"EIO (Input/output
    error): the camera at DIR answered mmap with 0 descriptors"``)."""
    code = exc.errno or 0
    name = f"{errno.errorcode.get(code, str(code))} ({os.strerror(code)})"
    detail = exc.strerror or ""
    return f"{name}: {detail}" if detail and detail != os.strerror(code) else name
