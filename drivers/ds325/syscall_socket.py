"""The DS325 driver's system calls carried over a Unix socket, to a camera in another process.

:class:`SocketTransport` is a :class:`~drivers.ds325.v4l2.V4l2Transport`: ``open``, ``close``,
``ioctl``, ``mmap`` and ``select`` are each sent as one request to whatever
serves ``DIR/syscalls.sock`` and answered with the kernel's result (an errno, or the structure as
the kernel would have filled it in place); sysfs is read as files at ``DIR/sys``. The config
selects it (``[camera] driver = "ds325"`` with ``syscall_dir = DIR``); everything above this seam,
the driver's V4L2 streaming, the extension-unit sequences, discovery in sysfs, depth unpacking, is
the same code that runs on the kernel. It exists for the emulated robot
(``python -m hal_fakes.emulators.robot`` serves the DS325 emulator there); the real robot leaves
``syscall_dir`` empty and makes the calls to the kernel (:class:`~drivers.ds325.v4l2.LinuxTransport`).

Memory is mapped as from a kernel: the answer to ``mmap`` carries the capture buffer's file
descriptor (a memfd, passed with ``SCM_RIGHTS``), which is mapped shared here, so the camera's
frames land in the driver's mapping and a ``VIDIOC_DQBUF`` answer is the structure alone: no frame
bytes cross the socket, as none cross the kernel boundary with DMA. A driver that reads a buffer
only between DQBUF and QBUF, as V4L2 requires, sees what it would see on the kernel.
``UVCIOC_CTRL_QUERY`` carries its ``data`` pointer's bytes both ways, as the UVC driver copies
them from and to user space.

The wire (little-endian): a request is ``u32 length, u8 op`` and the op's fields; an answer is
``u32 length, i32 errno`` and its payload (an ``mmap`` answer has none, and one descriptor). A
lost connection is ``ENODEV`` for every call, as an unplugged USB camera; the next ``open``
connects again (a camera plugged back in).
"""

from __future__ import annotations

import ctypes
import errno
import mmap
import os
import socket
import struct
import threading
import time
from pathlib import Path

from drivers.ds325 import v4l2

OP_OPEN, OP_CLOSE, OP_IOCTL, OP_MMAP, OP_WAIT, OP_MONOTONIC = range(1, 7)
HEADER = struct.Struct("<IB")
"""Request header: length of what follows the length field, op."""
ANSWER = struct.Struct("<Ii")
"""Answer header: length of the payload, errno (0: success)."""
FD_REQUEST = struct.Struct("<iI")
"""An ioctl: fd, request number; the argument's bytes follow."""
MMAP_REQUEST = struct.Struct("<iIq")
WAIT_REQUEST = struct.Struct("<id")
MAX_REQUEST = 1 << 16
"""Longest request (structures are a few hundred bytes; a path at most 4 KiB)."""
MAX_ANSWER = 1 << 16
"""Longest answer: a structure, or an extension-unit query's data (frames never cross)."""
SOCKET_NAME = "syscalls.sock"
SYSFS_NAME = "sys"


def ioctl_size(request: int) -> int:
    """The argument size the request number encodes (``_IOC_SIZE``)."""
    return (request >> 16) & 0x3FFF


class SocketTransport:
    """The driver's system calls, to the server at ``directory/syscalls.sock``; thread-safe (one
    call at a time on the connection, as the answers come in order)."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self.path = self.directory / SOCKET_NAME
        self.sysfs_root = self.directory / SYSFS_NAME
        self._sock: socket.socket | None = None
        self._lock = threading.Lock()

    # -- the connection --------------------------------------------------------------------
    def _connect(self) -> socket.socket:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.settimeout(5.0)
            sock.connect(str(self.path))
        except OSError as exc:
            sock.close()
            raise OSError(errno.ENODEV, f"no camera at {self.path}: {exc.strerror or exc}") from exc
        sock.settimeout(None)
        self._sock = sock
        return sock

    def _drop(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            sock.close()

    def disconnect(self) -> None:
        """Close the connection (the server closes every fd it had opened for it)."""
        with self._lock:
            self._drop()

    def _call(self, op: int, body: bytes, *, connect: bool = False) -> tuple[bytes, list[int]]:
        """One request and its answer (payload, descriptors passed with it); raises OSError with
        the server's errno."""
        received: list[int] = []
        with self._lock:
            sock = self._sock
            if sock is None:
                if not connect:
                    raise OSError(errno.ENODEV, f"the camera at {self.path} is gone")
                sock = self._connect()
            try:
                sock.sendall(HEADER.pack(len(body) + 1, op) + body)
                head, received, _flags, _addr = socket.recv_fds(sock, ANSWER.size, 2)
                if not head:
                    raise ConnectionError("the connection closed")
                length, code = ANSWER.unpack(head + _recv_exact(sock, ANSWER.size - len(head)))
                if length > MAX_ANSWER:
                    raise ConnectionError(f"an answer of {length} bytes")
                payload = _recv_exact(sock, length)
            except OSError as exc:
                _close_all(received)
                self._drop()
                raise OSError(errno.ENODEV, f"the camera at {self.path} is gone: {exc}") from exc
        if code:
            _close_all(received)
            raise OSError(code, os.strerror(code))
        return payload, received

    # -- the system calls ------------------------------------------------------------------
    def _answer(self, op: int, body: bytes, *, connect: bool = False) -> bytes:
        """The payload of a call whose answer passes no descriptor."""
        payload, received = self._call(op, body, connect=connect)
        if received:
            _close_all(received)
            raise OSError(errno.EIO, f"the camera at {self.path} passed a descriptor with op {op}")
        return payload

    def open(self, path: str) -> int:
        answer = self._answer(OP_OPEN, os.fsencode(path), connect=True)
        (fd,) = struct.unpack("<i", answer)
        return int(fd)

    def close(self, fd: int) -> None:
        self._answer(OP_CLOSE, struct.pack("<i", fd))

    def ioctl(self, fd: int, request: int, arg: v4l2.IoctlArg) -> None:
        size = ctypes.sizeof(arg)
        if size != ioctl_size(request):
            raise OSError(errno.EINVAL, f"ioctl {request:#x} takes {ioctl_size(request)} bytes, not {size}")
        raw = ctypes.string_at(ctypes.addressof(arg), size)
        if request == v4l2.UVCIOC_CTRL_QUERY:
            query = v4l2.XuControlQuery.from_buffer_copy(raw)
            data = ctypes.string_at(query.data, query.size) if query.data else b""
            answer = self._answer(OP_IOCTL, FD_REQUEST.pack(fd, request) + raw + data)
            if query.data and len(answer) == query.size:
                ctypes.memmove(query.data, answer, query.size)  # the control's bytes, copied back
            return
        answer = self._answer(OP_IOCTL, FD_REQUEST.pack(fd, request) + raw)
        if len(answer) != size:
            raise OSError(errno.EIO, f"an answer of {len(answer)} bytes to ioctl {request:#x}")
        ctypes.memmove(ctypes.addressof(arg), answer, size)

    def mmap(self, fd: int, length: int, offset: int) -> mmap.mmap:
        """A shared mapping of the camera's buffer: the memfd the answer passes, mapped here."""
        _, received = self._call(OP_MMAP, MMAP_REQUEST.pack(fd, length, offset))
        try:
            if len(received) != 1:
                raise OSError(errno.EIO, f"the camera at {self.path} answered mmap with {len(received)} descriptors")
            if os.fstat(received[0]).st_size < length:
                raise OSError(errno.EIO, f"the camera at {self.path} passed a buffer smaller than {length} bytes")
            return mmap.mmap(received[0], length, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
        finally:
            _close_all(received)  # the mapping holds the pages

    def wait_readable(self, fd: int, timeout: float) -> bool:
        answer = self._answer(OP_WAIT, WAIT_REQUEST.pack(fd, max(0.0, timeout)))
        return bool(answer[:1] == b"\x01")

    def monotonic(self) -> float:
        """CLOCK_MONOTONIC, read here: it is one clock for every process of the machine (the
        emulator's buffers are stamped on it), and reading it must never fail, even with the
        camera gone (the driver calls it outside its system-call error handling, as the kernel's
        clock cannot fail)."""
        return time.monotonic()


def _close_all(fds: list[int]) -> None:
    for fd in fds:
        os.close(fd)


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    data = bytearray(n)
    view = memoryview(data)
    got = 0
    while got < n:
        k = sock.recv_into(view[got:])
        if k == 0:
            raise ConnectionError("the connection closed")
        got += k
    return bytes(data)
