"""An emulated SoftKinetic DS325 at the system-call boundary of the ``ds325`` driver.

:class:`DS325Emulator` is a V4L2 transport (the driver's system-call seam): it lays out a small sysfs
tree (a laptop webcam and the DS325 with its colour, depth and two metadata nodes), and answers
``open``, the V4L2 ioctls (QUERYCAP, ENUM_FRAMESIZES, S_FMT, S_PARM, REQBUFS, QUERYBUF, QBUF,
DQBUF, STREAMON/OFF), ``mmap`` and the UVC extension-unit query like the camera: frames are
captured on the injected clock (colour 30 fps, depth/IR 60 fps) into queued buffers only (a frame
with no free buffer is dropped, as the kernel does), with V4L2 sequence numbers and timestamps.

Frames come from a frame source (the rendered fake world, :mod:`hal_fakes.world`, or the empty
room by default): colour packed as YUYV (or JPEG for MJPG), depth and IR packed by the documented
layout (32-byte blocks of 8 ``(ir, flag1)`` then 8 ``(depth, flag2)`` pairs). Until the complete
start sequence has been written to extension unit 6, selector 2 (since the last reset), the
emitter is off and depth frames are all zero bytes, as on the real camera. Every extension-unit
query is recorded (:attr:`DS325Emulator.xu_log`) so tests can assert the exact sequences.

How codes relate to millimetres on the real camera is not published; the emulator's sensor model
is this project's invention (:mod:`hal_fakes.emulators.ds325_sensor`). The kernel numbers and the
extension-unit sequences are the emulator's own (:mod:`hal_fakes.emulators.ds325_uvc`, from the
kernel headers and the reference driver), so a wrong number in the driver fails against it.
"""

from __future__ import annotations

import ctypes
import errno
import shutil
import tempfile
from collections import deque
from dataclasses import dataclass, field
from mmap import mmap as memory_map
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import cv2
import numpy as np
import numpy.typing as npt

from hal_fakes.camera import EmptyRoom, FrameSource
from hal_fakes.emulators import ds325_uvc as v4l2
from hal_fakes.emulators.ds325_buffers import MappedBuffer
from hal_fakes.emulators.ds325_sensor import (
    FlatWall,
    encode_depth,
    ir_from_depth,
    pack_bytes,
    pack_depth_ir,
    pack_yuyv,
)
from hal_fakes.emulators.ds325_uvc import XuQuery
from mini_hw.clock import Clock, SimulatedClock
from mini_hw.devices.camera import CameraInfo


@dataclass
class _Node:
    """One emulated /dev/videoN."""

    number: int
    kind: Literal["color", "depth", "meta", "webcam"]
    sizes: dict[int, list[tuple[int, int]]]
    fps: float
    width: int = 0
    height: int = 0
    pixel_format: int = 0
    buffers: list[MappedBuffer] = field(default_factory=list)
    queued: deque[int] = field(default_factory=deque)
    done: deque[tuple[int, int, float]] = field(default_factory=deque)
    """Filled buffers: (index, sequence, timestamp); the bytes are packed at dequeue time."""
    streaming: bool = False
    t0: float = 0.0
    next_index: int = 0
    dropped: int = 0


class DS325Emulator:
    """The camera behind the driver's transport; ``source`` renders what it sees."""

    def __init__(
        self,
        source: FrameSource | None = None,
        *,
        clock: Clock | None = None,
        present: bool = True,
        usb_path: str = "1-1.2",
    ) -> None:
        self.clock: Clock = clock if clock is not None else SimulatedClock()
        self.info = CameraInfo()
        self.source: FrameSource = source if source is not None else EmptyRoom(self.info)
        self._tmp = Path(tempfile.mkdtemp(prefix="ds325-emulator-"))
        self.sysfs_root = self._tmp / "sys"
        self.usb_path = usb_path
        yuyv, mjpg = v4l2.PIX_FMT_YUYV, v4l2.PIX_FMT_MJPEG
        self.nodes: dict[int, _Node] = {0: _Node(0, "webcam", {yuyv: [(640, 480)]}, 30.0)}
        if present:
            self.nodes[2] = _Node(2, "color", {yuyv: [(640, 480), (1280, 720)], mjpg: [(1280, 720)]}, 30.0)
            self.nodes[3] = _Node(3, "meta", {}, 30.0)
            self.nodes[4] = _Node(4, "depth", {yuyv: [(640, 240)]}, 60.0)
            self.nodes[5] = _Node(5, "meta", {}, 60.0)
        self._make_sysfs()
        self._fds: dict[int, int] = {}  # fd -> node number
        self._next_fd = 100
        self.calls: list[str] = []
        """Every ioctl by name, in order (``"video4 VIDIOC_STREAMON"``...)."""
        self.xu_log: list[XuQuery] = []
        """Every extension-unit query, in order."""
        self._control = bytes(v4l2.XU_PAYLOAD_SIZE)
        self.emitter_on = False
        self.unplugged = False
        self._failures: dict[str, tuple[int, int]] = {}  # call name -> (calls to let pass, errno)
        self._render_key: int | None = None
        self.last_render: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint16], npt.NDArray[np.uint16]] | None = None
        """The source's latest frame (colour, depth mm, confidence), which the frames in flight show."""

    # -- the sysfs tree ---------------------------------------------------------------------
    def _make_sysfs(self) -> None:
        devices = self.sysfs_root / "devices" / "pci0000:00" / "0000:00:14.0" / "usb1"
        cls = self.sysfs_root / "class" / "video4linux"
        cls.mkdir(parents=True)
        usb = {"webcam": ("1-5", "04f2", "b6d9"), "ds325": (self.usb_path, "2113", "0145")}
        for node in self.nodes.values():
            usb_name, vendor, product = usb["webcam" if node.kind == "webcam" else "ds325"]
            interface_no = {"webcam": 0, "color": 0, "meta": 0, "depth": 1}[node.kind]
            usb_dir = devices / usb_name
            usb_dir.mkdir(parents=True, exist_ok=True)
            (usb_dir / "idVendor").write_text(vendor + "\n")
            (usb_dir / "idProduct").write_text(product + "\n")
            if node.kind == "meta":
                interface_no = 0 if node.number == 3 else 1
            interface = usb_dir / f"{usb_name}:1.{interface_no}"
            video = interface / "video4linux" / f"video{node.number}"
            video.mkdir(parents=True)
            (video / "index").write_text("1\n" if node.kind == "meta" else "0\n")
            (video / "device").symlink_to(interface)
            (cls / f"video{node.number}").symlink_to(video)

    def dispose(self) -> None:
        """Remove the emulator's sysfs tree."""
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> DS325Emulator:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.dispose()

    # -- faults -----------------------------------------------------------------------------
    def fail(self, call: str, *, after: int = 0, error: int = errno.EIO) -> None:
        """Make the call ``call`` (``"UVCIOC_CTRL_QUERY"``, ``"open"``...) fail once, after ``after`` successes."""
        self._failures[call] = (after, error)

    def unplug(self) -> None:
        """From now on every call fails with ENODEV, and the emitter is off (no power)."""
        self.unplugged = True
        self.emitter_on = False

    def _check(self, call: str) -> None:
        if self.unplugged:
            raise OSError(errno.ENODEV, "No such device")
        if call in self._failures:
            left, error = self._failures[call]
            if left <= 0:
                del self._failures[call]
                raise OSError(error, f"injected {call} failure")
            self._failures[call] = (left - 1, error)

    # -- the transport ------------------------------------------------------------------------
    def open(self, path: str) -> int:
        self._check("open")
        number = int(path.removeprefix("/dev/video")) if path.startswith("/dev/video") else -1
        if number not in self.nodes:
            raise OSError(errno.ENOENT, f"No such file or directory: {path!r}")
        fd = self._next_fd
        self._next_fd += 1
        self._fds[fd] = number
        return fd

    def close(self, fd: int) -> None:
        number = self._fds.pop(fd, None)
        if number is None:
            raise OSError(errno.EBADF, "Bad file descriptor")
        node = self.nodes[number]
        node.streaming = False
        node.buffers, node.queued, node.done = [], deque(), deque()

    def mmap(self, fd: int, length: int, offset: int) -> memory_map:
        """The driver's own mapping of the buffer at ``offset``: the emulator's writes show in it."""
        return self.buffer(fd, length, offset).map()

    def buffer(self, fd: int, length: int, offset: int) -> MappedBuffer:
        """The buffer that ``mmap(fd, length, offset)`` maps; EINVAL for an offset or length that
        no buffer of the node has, as ``mmap(2)`` on a V4L2 node."""
        self._check("mmap")
        node = self._node(fd)
        index = offset // 0x100000
        if offset % 0x100000 or index >= len(node.buffers) or length != len(node.buffers[index]):
            raise OSError(errno.EINVAL, "Invalid argument")
        return node.buffers[index]

    def monotonic(self) -> float:
        return self.clock.now()

    def wait_readable(self, fd: int, timeout: float) -> bool:
        node = self._node(fd)
        if not node.streaming:
            raise OSError(errno.EINVAL, "not streaming")
        self._capture(node)
        if node.done:
            return True
        if not node.queued:
            self.clock.sleep(timeout)
            return False
        ready = node.t0 + (node.next_index + 1) / node.fps
        wait = ready - self.clock.now()
        if wait > timeout:
            self.clock.sleep(timeout)
            return False
        self.clock.sleep(wait)
        self._capture(node)
        return bool(node.done)

    def ioctl(self, fd: int, request: int, arg: Any) -> None:
        """Answer one ioctl; ``arg`` is the caller's ctypes structure (fields by their kernel names)."""
        node = self._node(fd)
        name = v4l2.REQUEST_NAMES.get(request)
        self.calls.append(f"video{node.number} {name or hex(request)}")
        self._check(name or "ioctl")
        handler = {
            v4l2.VIDIOC_QUERYCAP: self._querycap,
            v4l2.VIDIOC_ENUM_FRAMESIZES: self._enum_framesizes,
            v4l2.VIDIOC_S_FMT: self._s_fmt,
            v4l2.VIDIOC_S_PARM: self._s_parm,
            v4l2.VIDIOC_REQBUFS: self._reqbufs,
            v4l2.VIDIOC_QUERYBUF: self._querybuf,
            v4l2.VIDIOC_QBUF: self._qbuf,
            v4l2.VIDIOC_DQBUF: self._dqbuf,
            v4l2.VIDIOC_STREAMON: self._streamon,
            v4l2.VIDIOC_STREAMOFF: self._streamoff,
            v4l2.UVCIOC_CTRL_QUERY: self._xu_query,
        }.get(request)
        if handler is None:
            raise OSError(errno.ENOTTY, "Inappropriate ioctl for device")
        handler(node, arg)

    def _node(self, fd: int) -> _Node:
        if self.unplugged:
            raise OSError(errno.ENODEV, "No such device")
        if fd not in self._fds:
            raise OSError(errno.EBADF, "Bad file descriptor")
        return self.nodes[self._fds[fd]]

    # -- V4L2 ------------------------------------------------------------------------------
    def _querycap(self, node: _Node, cap: Any) -> None:
        cap.driver, cap.card = b"uvcvideo", b"DepthSense 325" if node.kind != "webcam" else b"Integrated Camera"
        caps = v4l2.CAP_META_CAPTURE if node.kind == "meta" else v4l2.CAP_VIDEO_CAPTURE
        cap.device_caps = caps | v4l2.CAP_STREAMING
        cap.capabilities = cap.device_caps | v4l2.CAP_DEVICE_CAPS

    def _enum_framesizes(self, node: _Node, query: Any) -> None:
        sizes = node.sizes.get(query.pixel_format, [])
        if query.index >= len(sizes):
            raise OSError(errno.EINVAL, "Invalid argument")
        query.type = v4l2.FRMSIZE_TYPE_DISCRETE
        query.size.discrete.width, query.size.discrete.height = sizes[query.index]

    def _s_fmt(self, node: _Node, fmt: Any) -> None:
        if node.streaming or node.buffers:
            raise OSError(errno.EBUSY, "Device or resource busy")
        if fmt.type != v4l2.BUF_TYPE_VIDEO_CAPTURE or not node.sizes:
            raise OSError(errno.EINVAL, "Invalid argument")
        pix = fmt.fmt.pix
        if pix.pixelformat not in node.sizes:
            pix.pixelformat = next(iter(node.sizes))
        sizes = node.sizes[pix.pixelformat]
        if (pix.width, pix.height) not in sizes:  # the kernel picks the nearest size
            pix.width, pix.height = min(sizes, key=lambda s: abs(s[0] - pix.width) + abs(s[1] - pix.height))
        node.width, node.height, node.pixel_format = pix.width, pix.height, pix.pixelformat
        pix.field = v4l2.FIELD_NONE
        pix.bytesperline = pix.width * 2 if pix.pixelformat == v4l2.PIX_FMT_YUYV else 0
        pix.sizeimage = pix.width * pix.height * 2

    def _s_parm(self, node: _Node, parm: Any) -> None:
        timeperframe = parm.parm.capture.timeperframe
        timeperframe.numerator, timeperframe.denominator = 1, int(node.fps)  # the camera's only rate

    def _reqbufs(self, node: _Node, request: Any) -> None:
        if request.memory != v4l2.MEMORY_MMAP or request.type != v4l2.BUF_TYPE_VIDEO_CAPTURE:
            raise OSError(errno.EINVAL, "Invalid argument")
        if node.streaming:
            raise OSError(errno.EBUSY, "Device or resource busy")
        count = min(int(request.count), 8)
        node.buffers = [MappedBuffer(node.width * node.height * 2) for _ in range(count)]
        node.queued, node.done = deque(), deque()
        request.count = count

    def _querybuf(self, node: _Node, buf: Any) -> None:
        if buf.index >= len(node.buffers):
            raise OSError(errno.EINVAL, "Invalid argument")
        buf.length = len(node.buffers[buf.index])
        buf.m.offset = buf.index * 0x100000

    def _qbuf(self, node: _Node, buf: Any) -> None:
        if buf.index >= len(node.buffers) or buf.index in node.queued or any(d[0] == buf.index for d in node.done):
            raise OSError(errno.EINVAL, "Invalid argument")
        node.queued.append(int(buf.index))

    def _dqbuf(self, node: _Node, buf: Any) -> None:
        if not node.streaming:
            raise OSError(errno.EINVAL, "Invalid argument")
        self._capture(node)
        if not node.done:
            raise OSError(errno.EAGAIN, "Resource temporarily unavailable")
        index, sequence, stamp = node.done.popleft()
        used = self._fill(node, node.buffers[index], stamp)
        buf.index, buf.sequence, buf.bytesused, buf.flags = index, sequence, used, 0
        buf.timestamp.tv_sec = int(stamp)
        buf.timestamp.tv_usec = int(round((stamp - int(stamp)) * 1e6))
        buf.length = len(node.buffers[index])
        buf.m.offset = index * 0x100000

    def _streamon(self, node: _Node, _arg: ctypes.c_int) -> None:
        if not node.buffers:
            raise OSError(errno.EINVAL, "Invalid argument")
        if not node.streaming:
            node.streaming, node.t0, node.next_index = True, self.clock.now(), 0

    def _streamoff(self, node: _Node, _arg: ctypes.c_int) -> None:
        node.streaming = False
        node.queued, node.done = deque(), deque()

    def _capture(self, node: _Node) -> None:
        """Let the frames due by now land in queued buffers (or be dropped without one)."""
        if not node.streaming:
            return
        due = int((self.clock.now() - node.t0) * node.fps + 1e-9)
        while node.next_index < due:
            if not node.queued:
                node.dropped += due - node.next_index
                node.next_index = due
                break
            stamp = node.t0 + (node.next_index + 1) / node.fps
            node.done.append((node.queued.popleft(), node.next_index, stamp))
            node.next_index += 1

    # -- frame content ---------------------------------------------------------------------
    def _rendered(self, stamp: float) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint16], npt.NDArray[np.uint16]]:
        key = int(stamp * self.info.fps + 1e-6)  # depth frames between two colour frames share a render
        if key != self._render_key or self.last_render is None:
            self.last_render = self.source(key / self.info.fps, key)
            self._render_key = key
        return self.last_render

    def _fill(self, node: _Node, target: MappedBuffer, stamp: float) -> int:
        color, depth, _confidence = self._rendered(stamp)
        if node.kind == "depth":
            raw = pack_depth_ir(depth, ir_from_depth(depth)) if self.emitter_on else np.zeros((240, 1280), np.uint8)
            data = raw.tobytes()
        elif node.pixel_format == v4l2.PIX_FMT_MJPEG:
            ok, jpeg = cv2.imencode(".jpg", color, [cv2.IMWRITE_JPEG_QUALITY, 85])
            data = jpeg.tobytes() if ok else b""
        elif (node.width, node.height) == (color.shape[1], color.shape[0]):
            data = pack_yuyv(color).tobytes()
        else:
            data = pack_yuyv(np.asarray(cv2.resize(color, (node.width, node.height)), np.uint8)).tobytes()
        used = min(len(data), len(target))
        target[:used] = data[:used]
        return used

    # -- the extension unit ----------------------------------------------------------------
    def _xu_query(self, node: _Node, query: Any) -> None:
        if node.kind != "depth" or query.unit != v4l2.XU_UNIT or query.selector != v4l2.XU_SELECTOR:
            raise OSError(errno.ENOENT, "No such file or directory")
        if query.size != v4l2.XU_PAYLOAD_SIZE or not query.data:
            raise OSError(errno.EINVAL, "Invalid argument")
        if query.query == v4l2.UVC_SET_CUR:
            payload = bytes(query.data[i] for i in range(v4l2.XU_PAYLOAD_SIZE))
            self._control = payload
        elif query.query == v4l2.UVC_GET_CUR:
            payload = self._control
            for i, value in enumerate(payload):
                query.data[i] = value
        else:
            raise OSError(errno.EINVAL, "Invalid argument")
        step = XuQuery(int(query.query), payload)
        self.xu_log.append(step)
        if query.query == v4l2.UVC_SET_CUR and (payload[0] == 0x86 or payload[:2] == b"\x12\x4b"):
            self.emitter_on = False  # a reset, or the stop sequence's last write
        if tuple(self.xu_log[-len(v4l2.START_SEQUENCE) :]) == v4l2.START_SEQUENCE:
            self.emitter_on = True


__all__ = [
    "DS325Emulator",
    "FlatWall",
    "MappedBuffer",
    "encode_depth",
    "ir_from_depth",
    "pack_bytes",
    "pack_depth_ir",
    "pack_yuyv",
]
