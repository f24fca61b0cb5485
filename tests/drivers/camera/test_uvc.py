"""The ``uvc`` colour-only driver through OpenCV's real capture code, on a video file."""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from drivers.uvc.camera import UvcCamera, UvcParams
from mini_hw.clock import SimulatedClock
from mini_hw.errors import DeviceInitError
from mini_hw.testing.contract import CameraContract


def write_video(path: Path, frames: int = 10, size: tuple[int, int] = (640, 480)) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 30.0, size)
    assert writer.isOpened()
    yy, xx = np.mgrid[0 : size[1], 0 : size[0]]
    for n in range(frames):
        grey = (128 + 100 * np.sin((xx + 7 * n) / 17.0) * np.cos(yy / 23.0)).astype(np.uint8)
        writer.write(np.dstack([grey, grey // 2, 255 - grey]))
    writer.release()
    return path


def test_frames_are_colour_at_720p_with_no_depth(tmp_path: Path) -> None:
    video = write_video(tmp_path / "v.avi")
    with UvcCamera(UvcParams(device=str(video), backend="any"), clock=SimulatedClock()) as cam:
        frame = cam.read(timeout=1.0)  # type: ignore[attr-defined]
        assert frame.color.shape == (720, 1280, 3) and frame.color.std() > 10
        assert not frame.depth.any() and not cam.info.has_depth  # type: ignore[attr-defined]
        assert cam.frame_size == (640, 480)  # type: ignore[attr-defined]
        assert "colour only" in cam.health().detail
        numbers = [cam.read(timeout=1.0).frame_number for _ in range(15)]  # type: ignore[attr-defined]
        assert numbers == list(range(1, 16))  # the file loops


def test_a_missing_camera_is_one_clear_error() -> None:
    with pytest.raises(DeviceInitError, match="OpenCV cannot open '/dev/video-none'"):
        UvcCamera(UvcParams(device="/dev/video-none"), clock=SimulatedClock()).open()


class TestUvcCameraOnAVideoFile(CameraContract):
    video = write_video(Path(tempfile.mkdtemp(prefix="uvc-contract-")) / "contract.avi")

    def make_device(self) -> UvcCamera:
        return UvcCamera(UvcParams(device=str(self.video), backend="any"), clock=SimulatedClock())
