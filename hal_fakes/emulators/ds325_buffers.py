"""The DS325 emulator's capture buffers: shared memory, as the kernel's V4L2 buffers are.

Each buffer is a memfd the emulator writes frames into; the driver maps the same pages, so a
dequeued frame crosses no socket (:mod:`hal_fakes.emulators.ds325_server` passes the memfd to a
driver in another process with ``SCM_RIGHTS``).
"""

from __future__ import annotations

import os
import weakref
from mmap import MAP_SHARED, PROT_READ, PROT_WRITE
from mmap import mmap as memory_map


class MappedBuffer:
    """One capture buffer of the camera: pages of a memfd, into which the emulator writes frames.

    The driver maps the same pages, as it maps the kernel's buffers: :meth:`DS325Emulator.mmap`
    gives an in-process driver a mapping of its own, and the emulator's server process hands the
    memfd to a driver in another process with ``SCM_RIGHTS``
    (:mod:`hal_fakes.emulators.ds325_server`), so a dequeued frame moves no bytes across processes,
    as the kernel's DMA buffers move none. The memfd is closed when the buffer is dropped (a new
    ``REQBUFS``, ``close``); a driver's mapping stays valid after that, as after the kernel frees
    its buffers' last reference.
    """

    def __init__(self, size: int) -> None:
        fd = os.memfd_create("ds325-capture-buffer", os.MFD_CLOEXEC)
        try:
            os.ftruncate(fd, size)
            self.memory = memory_map(fd, size)
        except OSError:
            os.close(fd)
            raise
        self.fd = fd
        """The memfd of the pages, to map again or to pass to another process."""
        weakref.finalize(self, os.close, fd)

    def __len__(self) -> int:
        return len(self.memory)

    def __setitem__(self, key: slice, value: bytes) -> None:
        self.memory[key] = value

    def map(self) -> memory_map:
        """A new shared mapping of the buffer's pages (what ``mmap(2)`` of the node gives)."""
        return memory_map(self.fd, len(self.memory), MAP_SHARED, PROT_READ | PROT_WRITE)
