"""The ``ds325`` driver on the DS325 emulator in another thread's server, over the syscall socket.

The capture buffers are shared memory, as the kernel's are: the driver maps the memfd each
``mmap`` answer passes, so frames land in its mapping and never cross the socket.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from drivers.ds325.camera import DS325Camera
from hal_fakes.emulators.ds325_server import OP_MMAP, SyscallServer
from mini_hw.clock import MonotonicClock
from mini_hw.errors import HalError
from tests.drivers.camera.conftest import calibrated_params


@pytest.fixture
def server() -> Iterator[SyscallServer]:
    directory = Path(tempfile.mkdtemp(prefix="ds325-", dir="/tmp"))  # a socket path under 108 bytes
    srv = SyscallServer(directory, user="room")
    thread = threading.Thread(target=srv.serve_forever, name="ds325-test-server", daemon=True)
    thread.start()
    try:
        yield srv
    finally:
        srv.stop()
        thread.join(timeout=10)
        shutil.rmtree(directory, ignore_errors=True)


def test_frames_arrive_through_shared_buffers_and_no_frame_bytes_cross_the_socket(
    server: SyscallServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    received = [0]
    answer = server._answer

    def counted(*args: Any) -> Any:
        result = answer(*args)
        received[0] += len(result[1])  # the payload the server sends after the answer's header
        return result

    monkeypatch.setattr(server, "_answer", counted)
    camera = DS325Camera(calibrated_params(syscall_dir=str(server.dir)), clock=MonotonicClock())
    camera.open()
    try:
        opened = received[0]
        frames = [camera.read(timeout=2.0) for _ in range(10)]
    finally:
        camera.close()
    assert [f.frame_number for f in frames] == sorted({f.frame_number for f in frames})
    color, depth = frames[-1].color, frames[-1].depth
    assert color.shape == (720, 1280, 3) and color.std() > 5  # the rendered room, not a blank buffer
    assert depth is not None and np.count_nonzero(depth) > depth.size // 4  # the emitter is on
    # A 1280x720 YUYV frame is 1,843,200 bytes and a depth frame 307,200: ten of each did not cross.
    assert received[0] - opened < 64 * 1024, received[0] - opened


def test_an_mmap_answer_without_a_descriptor_is_one_clear_error(
    server: SyscallServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    answer = server._answer

    def no_descriptor(op: int, body: bytes, fds: set[int]) -> tuple[int, bytes, int | None]:
        code, payload, memfd = answer(op, body, fds)
        return (code, payload, None) if op == OP_MMAP else (code, payload, memfd)

    monkeypatch.setattr(server, "_answer", no_descriptor)
    camera = DS325Camera(calibrated_params(syscall_dir=str(server.dir)), clock=MonotonicClock())
    with pytest.raises(HalError) as caught:
        camera.open()
    camera.close()
    assert "answered mmap with 0 descriptors" in str(caught.value)
    assert "\n" not in str(caught.value)
