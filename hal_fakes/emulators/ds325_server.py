"""The DS325 emulator as its own process: the kernel's side of :mod:`drivers.ds325.syscall_socket`.

:class:`SyscallServer` answers the ``ds325`` driver's system calls, sent over the Unix socket
``DIR/syscalls.sock``, with a :class:`~hal_fakes.emulators.ds325.DS325Emulator` on the real
monotonic clock, and links ``DIR/sys`` to the emulator's sysfs tree, so a driver in another process
(``mini run`` with ``[camera] syscall_dir = DIR``) finds the camera by its USB id, streams both
nodes and starts the emitter exactly as on the kernel. What is emulated is the layer below the
driver's :class:`~drivers.ds325.v4l2.V4l2Transport`: the uvcvideo driver and the camera.

The ioctl arguments cross as the kernel copies them (into the structures of
:mod:`hal_fakes.emulators.ds325_abi`, from the UAPI headers): the structure's bytes (the size the request
number encodes) in and out, the extension-unit query's ``data`` bytes in and out. The capture
buffers are shared memory, as the kernel's are: the answer to an ``mmap`` carries the buffer's
memfd (``SCM_RIGHTS``), the driver maps it, and the emulator's frames land in those pages, so a
``VIDIOC_DQBUF`` answer is the structure alone. Each connection is one process's open
files: when it closes (the process ended, even by SIGKILL) its nodes are closed, as the kernel does.

The scene in front of the camera is a user at one of three places (``away``, ``room``: standing
2.5 m away, ``seated``: 0.5 m away), rendered by :class:`~hal_fakes.world.render.SceneRenderer`;
:meth:`SyscallServer.place_user` moves them (the robot emulator's ``mini emu user PLACE``).

    python -m hal_fakes.emulators.ds325_server --dir DIR [--user away|room|seated]   # prints DIR
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import errno
import functools
import os
import shutil
import socket
import struct
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from hal_fakes.emulators.ds325 import DS325Emulator
from hal_fakes.emulators.ds325_abi import ARG_TYPES, UvcXuControlQuery, ioctl_size
from hal_fakes.emulators.unix_server import UnixServer, run_process, say
from hal_fakes.world.render import SceneRenderer
from hal_fakes.world.scene import SceneState
from mini_hw.clock import MonotonicClock

# The wire of drivers/ds325/syscall_socket.py (its module docstring), little-endian.
OP_OPEN, OP_CLOSE, OP_IOCTL, OP_MMAP, OP_WAIT, OP_MONOTONIC = range(1, 7)
HEADER = struct.Struct("<IB")  # request: length of what follows the length field, op
ANSWER = struct.Struct("<Ii")  # answer: payload length, errno
FD_REQUEST = struct.Struct("<iI")  # ioctl: fd, request number, then the argument's bytes
MMAP_REQUEST = struct.Struct("<iIq")  # fd, length, offset
WAIT_REQUEST = struct.Struct("<id")  # fd, timeout in seconds
MAX_REQUEST = 1 << 16
SOCKET_NAME, SYSFS_NAME = "syscalls.sock", "sys"

PLACES = {"away": SceneState.absent(), "room": SceneState.far(2.5), "seated": SceneState.near(0.5)}


class PlacedUser:
    """A scene provider: the user stays where :meth:`place` last put them."""

    def __init__(self, place: str = "away") -> None:
        self.state = PLACES[place]
        self.place = place

    def move(self, place: str) -> None:
        if place not in PLACES:
            raise ValueError(f"no place {place!r} (known: {', '.join(PLACES)})")
        self.state, self.place = PLACES[place], place

    def scene(self, now: float) -> SceneState:
        return self.state


class SyscallServer:
    """Serves ``emulator`` at ``directory/syscalls.sock``; one thread per connected process."""

    def __init__(self, directory: str | Path, *, user: str = "away", seed: int = 0) -> None:
        self.dir = Path(directory).resolve()
        self.dir.mkdir(parents=True, exist_ok=True)
        self.user = PlacedUser(user)
        self.emulator = DS325Emulator(SceneRenderer(self.user, seed=seed), clock=MonotonicClock())
        self._lock = threading.Lock()  # one camera: one call at a time, in arrival order
        self._link_sysfs()
        self.server = UnixServer(self.dir / SOCKET_NAME, self._serve, name="ds325-conn")

    def _link_sysfs(self) -> None:
        link = self.dir / SYSFS_NAME
        if link.is_symlink():
            stale = Path(os.readlink(link)).parent
            link.unlink()
            if stale.name.startswith("ds325-emulator-"):  # left by a killed server: nobody else uses it
                shutil.rmtree(stale, ignore_errors=True)
        link.symlink_to(self.emulator.sysfs_root)

    def place_user(self, place: str) -> None:
        self.user.move(place)

    # -- serving -----------------------------------------------------------------------------
    def serve_forever(self) -> None:
        self.server.serve_forever()

    def stop(self) -> None:
        self.server.stop()
        with contextlib.suppress(FileNotFoundError):
            (self.dir / SYSFS_NAME).unlink()
        self.emulator.dispose()

    def _serve(self, conn: socket.socket) -> None:
        fds: set[int] = set()
        try:
            while not self.server.stopping.is_set():
                head = _recv(conn, HEADER.size)
                if head is None:
                    return
                length, op = HEADER.unpack(head)
                if not 1 <= length <= MAX_REQUEST:
                    return  # not a driver speaking: hang up
                body = _recv(conn, length - 1) if length > 1 else b""
                if body is None:
                    return
                code, payload, memfd = self._answer(op, body, fds)
                answer = ANSWER.pack(len(payload), code) + payload
                if memfd is None:
                    conn.sendall(answer)
                else:  # the buffer's memfd rides on the answer's first byte
                    sent = socket.send_fds(conn, [answer], [memfd])
                    conn.sendall(answer[sent:])
        except OSError:
            return
        finally:
            with self._lock:
                for fd in fds:  # the process is gone: the kernel closes its files
                    with contextlib.suppress(OSError):
                        self.emulator.close(fd)

    def _answer(self, op: int, body: bytes, fds: set[int]) -> tuple[int, bytes, int | None]:
        """(errno, payload, the memfd an ``mmap`` answer carries)."""
        try:
            with self._lock:
                if op == OP_MMAP:
                    fd, length, offset = MMAP_REQUEST.unpack(body)
                    self._own(fd, fds)
                    return 0, b"", self.emulator.buffer(fd, length, offset).fd
                return 0, self._call(op, body, fds), None
        except OSError as exc:
            return exc.errno or errno.EIO, b"", None
        except (struct.error, ValueError, UnicodeDecodeError, KeyError):
            return errno.EINVAL, b"", None

    def _call(self, op: int, body: bytes, fds: set[int]) -> bytes:
        emulator = self.emulator
        if op == OP_OPEN:
            fd = emulator.open(os.fsdecode(body))
            fds.add(fd)
            return struct.pack("<i", fd)
        if op == OP_CLOSE:
            (fd,) = struct.unpack("<i", body)
            if fd not in fds:
                raise OSError(errno.EBADF, "Bad file descriptor")
            fds.discard(fd)
            emulator.close(fd)
            return b""
        if op == OP_IOCTL:
            return self._ioctl(body, fds)
        if op == OP_WAIT:
            fd, timeout = WAIT_REQUEST.unpack(body)
            self._own(fd, fds)
            return b"\x01" if emulator.wait_readable(fd, min(max(0.0, timeout), 5.0)) else b"\x00"
        if op == OP_MONOTONIC:
            return struct.pack("<d", emulator.monotonic())
        raise OSError(errno.ENOSYS, f"no system call {op}")

    @staticmethod
    def _own(fd: int, fds: set[int]) -> None:
        if fd not in fds:
            raise OSError(errno.EBADF, "Bad file descriptor")

    def _ioctl(self, body: bytes, fds: set[int]) -> bytes:
        fd, request = FD_REQUEST.unpack_from(body)
        self._own(fd, fds)
        kind = ARG_TYPES.get(request)
        if kind is None:
            raise OSError(errno.ENOTTY, "Inappropriate ioctl for device")
        size = ioctl_size(request)
        raw = body[FD_REQUEST.size : FD_REQUEST.size + size]
        if len(raw) != size or ctypes.sizeof(kind) != size:
            raise OSError(errno.EFAULT, "Bad address")
        arg = kind.from_buffer_copy(raw)
        if isinstance(arg, UvcXuControlQuery):
            data = body[FD_REQUEST.size + size :]
            if len(data) != arg.size:
                raise OSError(errno.EFAULT, "Bad address")
            buffer = (ctypes.c_uint8 * max(1, len(data))).from_buffer_copy(data or b"\x00")
            arg.data = ctypes.cast(buffer, ctypes.POINTER(ctypes.c_uint8)) if data else None
            self.emulator.ioctl(fd, request, arg)
            return bytes(buffer)[: len(data)]
        self.emulator.ioctl(fd, request, arg)
        return bytes(arg)


def _recv(conn: socket.socket, n: int) -> bytes | None:
    data = bytearray()
    while len(data) < n:
        chunk = conn.recv(n - len(data))
        if not chunk:
            return None
        data += chunk
    return bytes(data)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hal_fakes.emulators.ds325_server",
                                     description="The DS325 emulator in its own process, for the ds325 driver's "
                                                 "syscall_dir.")  # fmt: skip
    parser.add_argument("--dir", required=True, help="directory of the socket and the sysfs link")
    parser.add_argument("--user", choices=sorted(PLACES), default="away", help="where the user is at start")
    parser.add_argument("--seed", type=int, default=0, help="seed of the rendered noise")
    args = parser.parse_args(argv)
    try:
        server = SyscallServer(args.dir, user=args.user, seed=args.seed)
    except OSError as exc:
        say("ds325 emulator", str(exc))
        return 2
    return run_process(server.server, str(server.dir), functools.partial(_command, server), name="ds325")


def _command(server: SyscallServer, line: str) -> None:
    """A command of the robot emulator's control channel: ``user PLACE``."""
    words = line.split()
    if len(words) == 2 and words[0] == "user" and words[1] in PLACES:
        server.place_user(words[1])
        say("ds325 emulator", f"user {words[1]}")
    else:
        say("ds325 emulator", f"unknown command {line!r}")


if __name__ == "__main__":
    sys.exit(main())
