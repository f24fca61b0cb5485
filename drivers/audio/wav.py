"""Reading and writing 16-bit PCM WAV files, and resampling to the VAD's rate, with numpy only."""

from __future__ import annotations

import wave
from pathlib import Path

import numpy as np
import numpy.typing as npt

Int16Array = npt.NDArray[np.int16]


class WavError(ValueError):
    """The file is not a WAV this module can read (names the file)."""


def read_wav(path: str | Path) -> tuple[Int16Array, int]:
    """Samples (mono int16; channels are averaged) and the sample rate of a PCM WAV file."""
    try:
        with wave.open(str(path), "rb") as w:
            width, channels, rate, n = w.getsampwidth(), w.getnchannels(), w.getframerate(), w.getnframes()
            raw = w.readframes(n)
    except FileNotFoundError:
        raise WavError(f"{path}: no such file") from None
    except (wave.Error, EOFError) as exc:
        raise WavError(f"{path}: not a PCM WAV file ({exc})") from None
    data: npt.NDArray[np.int64]
    if width == 2:
        data = np.frombuffer(raw, dtype="<i2").astype(np.int64)
    elif width == 1:
        data = (np.frombuffer(raw, dtype=np.uint8).astype(np.int64) - 128) * 256
    elif width == 4:
        data = np.frombuffer(raw, dtype="<i4").astype(np.int64) // 65536
    else:
        raise WavError(f"{path}: {8 * width}-bit samples are not supported (use 8, 16 or 32-bit PCM)")
    if channels > 1:
        data = np.round(data.reshape(-1, channels).mean(axis=1)).astype(np.int64)
    return np.clip(data, -32768, 32767).astype(np.int16), rate


def write_wav(path: str | Path, samples: npt.NDArray[np.generic], rate: int) -> None:
    """Write mono 16-bit PCM (float input is taken as [-1, 1] and clipped)."""
    data = np.asarray(samples)
    if np.issubdtype(data.dtype, np.floating):
        data = np.clip(data * 32767.0, -32768, 32767)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(int(rate))
        w.writeframes(data.astype("<i2").tobytes())


def resample(samples: npt.NDArray[np.generic], rate_in: int, rate_out: int) -> Int16Array:
    """Resample mono audio: windowed-sinc low-pass below the lower Nyquist, then linear interpolation.

    Good enough for voice activity detection (it removes the aliasing a plain interpolation adds
    when downsampling, e.g. espeak-ng's 22 050 Hz to 16 kHz); not a high-fidelity resampler.
    """
    x = np.asarray(samples, dtype=np.float64)
    if rate_in == rate_out or x.size == 0:
        return np.clip(x, -32768, 32767).astype(np.int16)
    if rate_out < rate_in:
        cutoff = 0.45 * rate_out / rate_in  # in cycles per input sample
        taps = 63
        n = np.arange(taps) - (taps - 1) / 2
        kernel = 2 * cutoff * np.sinc(2 * cutoff * n) * np.hamming(taps)
        kernel /= kernel.sum()
        x = np.convolve(x, kernel, mode="same")
    n_out = int(round(x.size * rate_out / rate_in))
    t_out = np.arange(n_out) * (rate_in / rate_out)
    y = np.interp(t_out, np.arange(x.size), x)
    return np.clip(np.round(y), -32768, 32767).astype(np.int16)
