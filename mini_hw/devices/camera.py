"""The RGB-D camera: a SoftKinetic DS325 on Mini's base.

The DS325 gives a 320x240 depth map (millimetres, useful range about 0.2-1.5 m, field of view
74 x 58 degrees) and a 1280x720 colour image at up to 30 frames per second.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mini_hw import telemetry
from mini_hw.device import Device
from mini_hw.devices.checks import check_optional_timeout, is_integer, is_number
from mini_hw.errors import FrameError


@dataclass(frozen=True)
class CameraInfo:
    """What the camera delivers. Sizes are (width, height) in pixels."""

    color_size: tuple[int, int] = (1280, 720)
    depth_size: tuple[int, int] = (320, 240)
    fps: float = 30.0
    depth_fov_deg: tuple[float, float] = (74.0, 58.0)
    """Horizontal and vertical field of view of the depth sensor, degrees."""
    color_fov_deg: tuple[float, float] = (63.2, 49.3)
    """Horizontal and vertical field of view of the colour sensor, degrees."""
    depth_range_mm: tuple[int, int] = (200, 1500)
    """Closest and farthest distance the depth sensor measures reliably, millimetres."""
    has_depth: bool = True
    """False for a colour-only camera: its depth and confidence are all 0 (no reading)."""


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One synchronised capture.

    - ``color``: (height, width, 3) ``uint8``, BGR order (OpenCV's), 1280x720 on the DS325.
    - ``depth``: (height, width) ``uint16`` millimetres; 0 means "no reading" (too close, too far,
      saturated or low confidence).
    - ``confidence``: (height, width) ``uint16``, same size as ``depth``; higher is more reliable.
    - ``timestamp``: the injected clock's time of the capture, seconds.
    - ``frame_number``: increases by one per frame the camera produced; a gap means dropped frames.
    """

    color: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.uint16]
    confidence: npt.NDArray[np.uint16]
    timestamp: float
    frame_number: int


def validate_frame(frame: RGBDFrame, info: CameraInfo, device: str = "camera") -> RGBDFrame:
    """Check a frame against the camera's advertised sizes and types; raise :class:`FrameError`."""
    cw, ch = info.color_size
    dw, dh = info.depth_size
    _check_array(frame.color, (ch, cw, 3), np.uint8, "color", device)
    _check_array(frame.depth, (dh, dw), np.uint16, "depth", device)
    _check_array(frame.confidence, (dh, dw), np.uint16, "confidence", device)
    if not is_integer(frame.frame_number) or frame.frame_number < 0:
        raise FrameError(device, f"frame_number must be an int >= 0, got {frame.frame_number!r}")
    if not is_number(frame.timestamp) or not math.isfinite(frame.timestamp):
        raise FrameError(device, f"timestamp must be a finite number, got {frame.timestamp!r}")
    return frame


def _check_array(array: object, shape: tuple[int, ...], dtype: type, what: str, device: str) -> None:
    if not isinstance(array, np.ndarray):
        raise FrameError(device, f"{what} must be a numpy array, got {type(array).__name__}")
    if array.shape != shape:
        raise FrameError(device, f"{what} has shape {array.shape}, expected {shape}")
    if array.dtype != dtype:
        raise FrameError(device, f"{what} has dtype {array.dtype}, expected {np.dtype(dtype)}")


class Camera(Device):
    """An RGB-D camera."""

    kind = "camera"

    @property
    @abc.abstractmethod
    def info(self) -> CameraInfo:
        """Resolutions, frame rate, fields of view and depth range."""

    def read(self, timeout: float | None = 1.0) -> RGBDFrame:
        """The next frame, waiting at most ``timeout`` seconds (``None``: forever, ``0``: poll).

        Raises :class:`DeviceTimeoutError` when no frame arrives in time.
        """
        timeout = check_optional_timeout(self.name, "timeout", timeout)
        self._require_open()
        frame = validate_frame(self._read(timeout), self.info, self.name)
        if telemetry.CAMERA.subscribed:
            telemetry.CAMERA.publish(frame.timestamp, frame)
        return frame

    @abc.abstractmethod
    def _read(self, timeout: float | None) -> RGBDFrame: ...
