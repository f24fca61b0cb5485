"""Reading WAV files that may be hostile, writing 16-bit PCM ones, and resampling to the VAD's rate.

:func:`read_wav` parses the RIFF structure itself rather than with :mod:`wave`, because it must
trust nothing in the file: the standard module reads whatever a header claims, refuses
WAVE_FORMAT_EXTENSIBLE before 3.12 and float always, and raises bare ``EOFError`` or ``struct``
errors on a cut file. Here every chunk size is checked against the bytes actually left in the file,
the fmt fields against each other (block align = channels x bytes per sample, byte rate = rate x
block align), the rate against :data:`MIN_RATE`-:data:`MAX_RATE` (the resampler's bounds, so a file
claiming 1 Hz cannot make :func:`resample` allocate gigabytes), and the data against whole frames.
Memory is bounded by the file's size: nothing is allocated from a header number alone. Every
refusal is one :class:`WavError` line naming the file.

Supported: PCM 8 (unsigned), 16, 24 and 32-bit; IEEE float 32 and 64-bit; both also inside
WAVE_FORMAT_EXTENSIBLE (sox writes 24/32-bit and multichannel files that way). Refused by name:
compressed formats (A-law, mu-law, ADPCM, MP3...), RIFX (big-endian) and RF64 (over 4 GB).
"""

from __future__ import annotations

import os
import struct
import wave
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

Int16Array = npt.NDArray[np.int16]

MIN_RATE = 1_000
"""Lowest sample rate read (telephone audio is 8 kHz; below 1 kHz nothing is speech)."""
MAX_RATE = 384_000
"""Highest sample rate read (the highest common audio-interface rate)."""
MAX_CHANNELS = 64
MAX_FILE_BYTES = 1 << 30
"""A file over 1 GiB (an hour of 48 kHz stereo float is 1.4 GB) is refused before it is read."""

WAVE_FORMAT_PCM = 0x0001
WAVE_FORMAT_IEEE_FLOAT = 0x0003
WAVE_FORMAT_EXTENSIBLE = 0xFFFE
_FORMAT_NAMES = {
    0x0002: "Microsoft ADPCM",
    0x0006: "A-law",
    0x0007: "mu-law",
    0x0011: "IMA ADPCM",
    0x0031: "GSM 6.10",
    0x0050: "MPEG",
    0x0055: "MP3",
    0x00FF: "AAC",
    0x1610: "HE-AAC",
    0xF1AC: "FLAC",
}
_GUID_TAIL = b"\x00\x00\x00\x00\x10\x00\x80\x00\x00\xaa\x00\x38\x9b\x71"
"""The KSDATAFORMAT_SUBTYPE GUIDs end like this; their first two bytes are the format tag."""


class WavError(ValueError):
    """The file is not a WAV this module can read (names the file)."""


@dataclass(frozen=True)
class WavFormat:
    """The checked contents of a fmt chunk."""

    tag: int
    channels: int
    rate: int
    bits: int

    @property
    def block_align(self) -> int:
        return self.channels * self.bits // 8


def read_wav(path: str | Path) -> tuple[Int16Array, int]:
    """Samples (mono int16; channels are averaged) and the sample rate of a PCM or float WAV file."""
    name = str(path)
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size > MAX_FILE_BYTES:
                raise WavError(f"{name}: {size} bytes is too large for a recording (at most {MAX_FILE_BYTES})")
            blob = f.read(size + 1)
    except FileNotFoundError:
        raise WavError(f"{name}: no such file") from None
    except IsADirectoryError:
        raise WavError(f"{name}: is a directory, not a WAV file") from None
    except OSError as exc:
        raise WavError(f"{name}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:  # a path with a NUL character
        raise WavError(f"{name}: cannot read: {exc}") from None
    return decode_wav(blob, name)


def decode_wav(blob: bytes, name: str = "<bytes>") -> tuple[Int16Array, int]:
    """:func:`read_wav` of a file's bytes (``name`` is what errors call it)."""
    fmt, data = parse_wav(blob, name)
    return _to_mono_int16(fmt, data), fmt.rate


def parse_wav(blob: bytes, name: str = "<bytes>") -> tuple[WavFormat, bytes]:
    """The checked format and the whole frames of the data chunk of a WAV file's bytes."""
    if len(blob) < 12:
        raise WavError(f"{name}: not a PCM WAV file (only {len(blob)} bytes)")
    magic, riff_size, wave_id = struct.unpack("<4sI4s", blob[:12])
    if magic == b"RIFX":
        raise WavError(f"{name}: RIFX (big-endian) WAV files are not supported")
    if magic == b"RF64":
        raise WavError(f"{name}: RF64 (over 4 GB) WAV files are not supported")
    if magic != b"RIFF" or wave_id != b"WAVE":
        raise WavError(f"{name}: not a PCM WAV file (no RIFF/WAVE header)")
    if riff_size + 8 > len(blob):
        raise WavError(f"{name}: truncated: the header says {riff_size + 8} bytes, the file has {len(blob)}")
    end = riff_size + 8
    pos = 12
    fmt: WavFormat | None = None
    while pos + 8 <= end:
        chunk_id, chunk_size = struct.unpack("<4sI", blob[pos : pos + 8])
        body_start = pos + 8
        if chunk_size > end - body_start:
            what = chunk_id.decode("latin-1")
            raise WavError(
                f"{name}: truncated: chunk {what!r} says {chunk_size} bytes, {end - body_start} are left in the file"
            )
        body = blob[body_start : body_start + chunk_size]
        if chunk_id == b"fmt ":
            fmt = _parse_fmt(body, name)
        elif chunk_id == b"data":
            if fmt is None:
                raise WavError(f"{name}: the data chunk comes before the fmt chunk")
            if chunk_size % fmt.block_align:
                frames = chunk_size // fmt.block_align
                raise WavError(
                    f"{name}: the data ({chunk_size} bytes) is not whole frames of {fmt.block_align} bytes "
                    f"({fmt.channels} channel(s) x {fmt.bits} bits): cut after frame {frames}"
                )
            return fmt, body
        pos = body_start + chunk_size + (chunk_size & 1)  # chunks are padded to even sizes
    if fmt is None:
        raise WavError(f"{name}: not a PCM WAV file (no fmt chunk)")
    raise WavError(f"{name}: no data chunk (truncated?)")


def _parse_fmt(body: bytes, name: str) -> WavFormat:
    if len(body) < 16:
        raise WavError(f"{name}: the fmt chunk has {len(body)} bytes (at least 16 are needed)")
    tag, channels, rate, byte_rate, block_align, bits = struct.unpack("<HHIIHH", body[:16])
    if tag == WAVE_FORMAT_EXTENSIBLE:
        if len(body) < 40:
            raise WavError(f"{name}: WAVE_FORMAT_EXTENSIBLE fmt chunk has {len(body)} bytes (40 are needed)")
        valid_bits = struct.unpack("<H", body[18:20])[0]
        sub = body[24:40]
        if sub[2:] != _GUID_TAIL:
            raise WavError(f"{name}: WAVE_FORMAT_EXTENSIBLE with an unknown sub-format GUID {sub.hex()}")
        tag = struct.unpack("<H", sub[:2])[0]
        if valid_bits > bits:
            raise WavError(f"{name}: {valid_bits} valid bits in {bits}-bit samples")
    if tag not in (WAVE_FORMAT_PCM, WAVE_FORMAT_IEEE_FLOAT):
        what = _FORMAT_NAMES.get(tag, f"format 0x{tag:04x}")
        raise WavError(f"{name}: {what} audio is not supported (use PCM or float WAV)")
    if not 1 <= channels <= MAX_CHANNELS:
        raise WavError(f"{name}: {channels} channels (1-{MAX_CHANNELS} are supported)")
    if not MIN_RATE <= rate <= MAX_RATE:
        raise WavError(f"{name}: sample rate {rate} Hz is outside {MIN_RATE}-{MAX_RATE} Hz")
    allowed = (8, 16, 24, 32) if tag == WAVE_FORMAT_PCM else (32, 64)
    if bits not in allowed:
        kind = "PCM" if tag == WAVE_FORMAT_PCM else "float"
        raise WavError(f"{name}: {bits}-bit {kind} samples are not supported ({'/'.join(map(str, allowed))}-bit are)")
    fmt = WavFormat(tag, channels, rate, bits)
    if block_align != fmt.block_align:
        raise WavError(f"{name}: block align {block_align} does not match {channels} channel(s) x {bits} bits")
    if byte_rate != rate * block_align:
        raise WavError(f"{name}: byte rate {byte_rate} does not match {rate} Hz x {block_align} bytes a frame")
    return fmt


def _to_mono_int16(fmt: WavFormat, data: bytes) -> Int16Array:
    """Decode whole frames to int16, averaging channels (at most a few copies of the data's size)."""
    if fmt.tag == WAVE_FORMAT_IEEE_FLOAT:
        with np.errstate(invalid="ignore", over="ignore"):  # NaN and infinite samples are mapped below
            floats = np.frombuffer(data, dtype="<f4" if fmt.bits == 32 else "<f8").astype(np.float64)
        floats = np.nan_to_num(floats, nan=0.0, posinf=1.0, neginf=-1.0)
        samples = np.clip(floats, -1.0, 1.0) * 32767.0
    elif fmt.bits == 8:
        samples = (np.frombuffer(data, dtype=np.uint8).astype(np.float64) - 128.0) * 256.0
    elif fmt.bits == 16:
        samples = np.frombuffer(data, dtype="<i2").astype(np.float64)
    elif fmt.bits == 24:
        b = np.frombuffer(data, dtype=np.uint8).reshape(-1, 3).astype(np.int32)
        ints = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        samples = (np.where(ints >= 1 << 23, ints - (1 << 24), ints) / 256.0).astype(np.float64)
    else:
        samples = np.frombuffer(data, dtype="<i4").astype(np.float64) / 65536.0
    if fmt.channels > 1:
        samples = samples.reshape(-1, fmt.channels).mean(axis=1)
    return np.clip(np.round(samples), -32768, 32767).astype(np.int16)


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
    when downsampling, e.g. espeak-ng's 22 050 Hz to 16 kHz); not a high-fidelity resampler. Both
    rates must be in :data:`MIN_RATE`-:data:`MAX_RATE`, which bounds the output to
    ``MAX_RATE / MIN_RATE`` times the input's length.
    """
    for what, rate in (("input", rate_in), ("output", rate_out)):
        if not MIN_RATE <= rate <= MAX_RATE:
            raise ValueError(f"{what} rate {rate} Hz is outside {MIN_RATE}-{MAX_RATE} Hz")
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
