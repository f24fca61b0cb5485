"""Input checks shared by the detectors: what a depth map or a colour image must look like."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mini_hw.errors import FrameError


def depth_to_mm(depth: object, min_mm: int, max_mm: int, where: str = "perception") -> npt.NDArray[np.uint16]:
    """A 2-D depth map as ``uint16`` millimetres with every unusable pixel set to 0.

    Accepts any integer dtype (the DS325 SDK gives ``int16``: values <= 0 are invalid, 32002 is
    saturated and falls out of range) and float dtypes in millimetres, where NaN and infinities are
    invalid. Pixels outside ``[min_mm, max_mm]`` become 0. Raises :class:`FrameError` for anything
    that is not a non-empty 2-D numeric array.
    """
    if not isinstance(depth, np.ndarray):
        raise FrameError(where, f"depth must be a numpy array, got {type(depth).__name__}")
    if depth.ndim != 2 or depth.size == 0:
        raise FrameError(where, f"depth must be a non-empty 2-D array, got shape {depth.shape}")
    kind = depth.dtype.kind
    if kind in "ui":
        mm = depth if depth.dtype == np.uint16 else np.clip(depth, 0, 65535).astype(np.uint16)
    elif kind == "f":
        finite = np.isfinite(depth)
        mm = np.where(finite, np.clip(np.nan_to_num(depth, nan=0.0, posinf=0.0, neginf=0.0), 0, 65535), 0).astype(
            np.uint16
        )
    else:
        raise FrameError(where, f"depth must have an integer or float dtype, got {depth.dtype}")
    valid = (mm >= max(min_mm, 1)) & (mm <= max_mm)
    return np.where(valid, mm, np.uint16(0))


def to_grey(image: object, where: str = "face detector") -> npt.NDArray[np.uint8]:
    """A ``uint8`` grey image from a BGR ``(h, w, 3)``, BGRA ``(h, w, 4)`` or grey ``(h, w)`` one."""
    import cv2

    if not isinstance(image, np.ndarray):
        raise FrameError(where, f"image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise FrameError(where, f"image must have dtype uint8, got {image.dtype}")
    if image.size == 0:
        raise FrameError(where, f"image is empty, shape {image.shape}")
    if image.ndim == 2:
        grey = image
    elif image.ndim == 3 and image.shape[2] == 3:
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    elif image.ndim == 3 and image.shape[2] == 4:
        grey = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    else:
        raise FrameError(where, f"image must be (h, w), (h, w, 3) or (h, w, 4), got shape {image.shape}")
    return np.ascontiguousarray(grey)
