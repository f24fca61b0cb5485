"""The WAV reader against hostile and unusual files: every refusal is one WavError line."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drivers.audio.wav import MAX_RATE, MIN_RATE, WavError, decode_wav, read_wav, resample
from tests.fuzz.corpus import _extensible, _wav

TONE = (np.sin(np.arange(1600) / 7) * 12000).astype("<i2")


def pcm_header(rate: int, channels: int = 1, bits: int = 16, data_len: int = 0, *, tag: int = 1,
               fmt_len: int = 16, riff_extra: int = 0) -> bytes:  # fmt: skip
    align = channels * bits // 8
    fmt = struct.pack("<HHIIHH", tag, channels, rate, rate * align, align, bits) + b"\x00" * (fmt_len - 16)
    body_len = 4 + 8 + len(fmt) + 8 + data_len + riff_extra
    return (
        b"RIFF"
        + struct.pack("<I", body_len)
        + b"WAVE"
        + b"fmt "
        + struct.pack("<I", fmt_len)
        + fmt
        + b"data"
        + struct.pack("<I", data_len)
    )


def refused(blob: bytes, match: str) -> str:
    with pytest.raises(WavError, match=match) as info:
        decode_wav(blob, "rec.wav")
    message = str(info.value)
    assert message.startswith("rec.wav: ") and "\n" not in message
    return message


def test_a_32kb_file_that_says_1_hz_is_refused_before_any_allocation() -> None:
    data = TONE.tobytes() * 10
    refused(pcm_header(1, data_len=len(data)) + data, "sample rate 1 Hz is outside 1000-384000 Hz")
    refused(pcm_header(0, data_len=len(data)) + data, "sample rate 0 Hz")


def test_resample_refuses_rates_outside_its_bounds() -> None:
    with pytest.raises(ValueError, match="outside"):
        resample(TONE, 1, 16000)
    assert len(resample(TONE, MIN_RATE, 16000)) == 16 * len(TONE)
    assert len(resample(TONE, MAX_RATE, 16000)) == round(len(TONE) * 16000 / MAX_RATE)


def test_a_truncated_file_is_refused() -> None:
    data = TONE.tobytes()
    blob = pcm_header(16000, data_len=len(data)) + data
    refused(blob[:-1001], "truncated: the header says")
    fixed = blob[:4] + struct.pack("<I", len(blob) - 8 - 1001) + blob[8:-1001]
    refused(fixed, "truncated: chunk 'data' says 3200 bytes, 2199 are left")


def test_a_stereo_file_cut_mid_frame_and_an_odd_byte_are_refused() -> None:
    data = np.repeat(TONE, 2).tobytes()[:-1]
    refused(pcm_header(16000, 2, data_len=len(data), riff_extra=1) + data + b"\x00", "not whole frames of 4 bytes")
    data = TONE.tobytes()[:-1]
    refused(pcm_header(16000, data_len=len(data), riff_extra=1) + data + b"\x00", "cut after frame 1599")


def test_a_huge_fmt_length_is_refused() -> None:
    blob = b"RIFF" + struct.pack("<I", 100) + b"WAVE" + b"fmt " + struct.pack("<I", 0xFFFFFFF0) + bytes(88)
    refused(blob, "chunk 'fmt ' says 4294967280 bytes, 88 are left")


def test_inconsistent_fmt_fields_are_refused() -> None:
    data = TONE.tobytes()
    good = pcm_header(16000, data_len=len(data)) + data
    bad_align = good[:32] + struct.pack("<H", 3) + good[34:]
    refused(bad_align, "block align 3 does not match 1 channel")
    bad_rate = good[:28] + struct.pack("<I", 1) + good[32:]
    refused(bad_rate, "byte rate 1 does not match")


@pytest.mark.parametrize(
    ("tag", "name"), [(7, "mu-law"), (6, "A-law"), (2, "Microsoft ADPCM"), (0x55, "MP3"), (0x1234, "format 0x1234")]
)
def test_compressed_formats_are_refused_by_name(tag: int, name: str) -> None:
    refused(pcm_header(8000, tag=tag, bits=8, data_len=0), f"{name} audio is not supported")


def test_rifx_rf64_and_not_wav() -> None:
    refused(b"RIFX" + bytes(40), "RIFX")
    refused(b"RF64" + bytes(40), "RF64")
    refused(b"not audio at all", "not a PCM WAV file")
    refused(b"", "not a PCM WAV file")


def test_a_directory_and_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(WavError, match="is a directory"):
        read_wav(tmp_path)
    with pytest.raises(WavError, match="no such file"):
        read_wav(tmp_path / "missing.wav")


@pytest.mark.parametrize(
    "blob",
    [
        _wav(TONE, 16000),
        _wav(np.repeat(TONE, 2), 16000, channels=2),
        _wav((TONE // 256 + 128).astype(np.uint8), 16000),
        _wav(TONE.astype("<i4") << 16, 16000),
        _extensible(24, 1, 16000, 1, b"".join((int(v) * 256).to_bytes(3, "little", signed=True) for v in TONE)),
        _extensible(32, 1, 16000, 1, (TONE.astype("<i4") << 16).tobytes()),
        _extensible(32, 3, 16000, 1, (TONE / 32767).astype("<f4").tobytes()),
        _extensible(64, 3, 16000, 2, np.repeat(TONE / 32767, 2).astype("<f8").tobytes()),
    ],
    ids=["pcm16", "stereo16", "pcm8", "pcm32", "ext24", "ext32 (sox)", "ext-float32", "ext-float64-stereo"],
)
def test_every_supported_format_decodes_to_the_same_tone(blob: bytes) -> None:
    samples, rate = decode_wav(blob, "x.wav")
    assert rate == 16000 and len(samples) == len(TONE)
    assert np.max(np.abs(samples.astype(int) - TONE)) <= 256  # 8-bit keeps the top byte only


def test_float_nan_and_inf_samples_are_mapped_not_propagated() -> None:
    floats = np.array([np.nan, np.inf, -np.inf, 0.5], dtype="<f4")
    samples, _ = decode_wav(_extensible(32, 3, 16000, 1, floats.tobytes()), "x.wav")
    assert samples.tolist() == [0, 32767, -32767, 16384]


def test_mini_vad_on_a_hostile_file_is_one_line_and_exit_2(tmp_path: Path) -> None:
    path = tmp_path / "one-hz.wav"
    data = TONE.tobytes() * 10
    path.write_bytes(pcm_header(1, data_len=len(data)) + data)
    done = subprocess.run(
        [sys.executable, "-m", "mini_hw.cli", "vad", str(path)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    assert done.stderr.strip() == f"mini vad: {path}: sample rate 1 Hz is outside 1000-384000 Hz"
