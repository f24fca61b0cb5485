"""The mouth LEDs' track of a sound: how open the mouth is at each moment of the audio."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mini_hw.devices.leds import MOUTH_LEDS


def mouth_track(samples: npt.NDArray[np.int16], rate: int, fps: float, range_db: float) -> list[int]:
    """Mouth level (0-8) for each 1/fps of audio: RMS loudness, relative to the loudest frame."""
    hop = max(1, int(rate / fps))
    n = len(samples) // hop
    if n == 0:
        return []
    x = samples[: n * hop].astype(np.float64).reshape(n, hop)
    db = 10 * np.log10((x**2).mean(axis=1) + 1e-9)
    top = float(db.max())
    if top < 10 * np.log10(1e-9) + 1:  # digital silence
        return [0] * n
    levels = np.clip((db - (top - range_db)) / range_db, 0.0, 1.0) * MOUTH_LEDS
    return [int(v) for v in np.round(levels)]
