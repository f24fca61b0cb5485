"""Test signals and frame-level scoring for the voice activity detectors.

Speech is synthesised with ``espeak-ng`` (``-w`` writes a WAV), placed between stretches of
silence, and mixed with noise at a chosen signal-to-noise ratio. The truth is known from the clean
speech itself: a 10 ms frame is speech when the clean signal's energy there is within
``truth_db`` of the loudest frame. Precision and recall are counted on that 10 ms grid, for the
raw frame decisions of a detector and for its hangover-smoothed segments.

Used by the tests (``tests/drivers/audio``), ``benchmarks/bench_can_audio.py`` and the numbers in
``docs/performance.md``.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from drivers.audio.vad import SAMPLE_RATE, FrameDetector, Segment, SegmenterParams, frame_scores, segments_from_scores
from drivers.audio.wav import Int16Array, read_wav, resample

GRID_S = 0.01
BoolArray = npt.NDArray[np.bool_]


class EspeakMissing(RuntimeError):
    """espeak-ng is not installed (Debian package ``espeak-ng``)."""


def espeak_available() -> bool:
    return shutil.which("espeak-ng") is not None


def synthesize(text: str, voice: str = "en-us", *, speed_wpm: int = 160) -> Int16Array:
    """``text`` spoken by espeak-ng, as 16 kHz int16 samples."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        raise EspeakMissing("espeak-ng is not installed (Debian: apt install espeak-ng)")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "speech.wav"
        subprocess.run(
            [exe, "-v", voice, "-s", str(speed_wpm), "-w", str(out), "--", text],
            check=True,
            capture_output=True,
            timeout=30,
        )
        samples, rate = read_wav(out)
    return resample(samples, rate, SAMPLE_RATE)


@dataclass(frozen=True)
class Mixture:
    """A test recording and its truth."""

    audio: Int16Array
    truth: BoolArray
    """Speech on the 10 ms grid, from the clean signal's energy."""
    utterances: list[Segment]
    """Where each synthesised utterance sits (from its first to its last voiced 10 ms)."""
    snr_db: float | None


def _grid_energy_db(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    hop = int(GRID_S * SAMPLE_RATE)
    n = len(x) // hop
    e = (x[: n * hop].reshape(n, hop) ** 2).mean(axis=1)
    return np.asarray(10 * np.log10(e + 1e-9), dtype=np.float64)


def mix(
    utterances: Sequence[Int16Array],
    *,
    gap_s: float = 2.0,
    lead_s: float = 1.5,
    snr_db: float | None = None,
    noise: Literal["white", "pink", "hum"] = "white",
    seed: int = 0,
    truth_db: float = 35.0,
) -> Mixture:
    """Utterances separated by ``gap_s`` of silence, plus noise at ``snr_db`` (None: clean).

    The SNR is the speech power (over its voiced frames) against the noise power.
    """
    rng = np.random.default_rng(seed)
    parts: list[npt.NDArray[np.float64]] = [np.zeros(int(lead_s * SAMPLE_RATE))]
    for u in utterances:
        parts.append(u.astype(np.float64))
        parts.append(np.zeros(int(gap_s * SAMPLE_RATE)))
    clean = np.concatenate(parts)
    energy = _grid_energy_db(clean)
    truth = energy > energy.max() - truth_db
    hop = int(GRID_S * SAMPLE_RATE)
    segments: list[Segment] = []
    offset = len(parts[0])
    for u in utterances:
        lo, hi = offset // hop, (offset + len(u)) // hop
        idx = np.flatnonzero(truth[lo:hi])
        if len(idx):
            segments.append(Segment(float((lo + idx[0]) * GRID_S), float((lo + idx[-1] + 1) * GRID_S)))
        offset += len(u) + int(gap_s * SAMPLE_RATE)
    audio = clean
    if snr_db is not None:
        voiced = np.repeat(truth, hop)[: len(clean)]
        speech_power = float(np.mean(clean[: len(voiced)][voiced] ** 2))
        n = _noise(noise, len(clean), rng)
        n *= np.sqrt(speech_power / 10 ** (snr_db / 10) / np.mean(n**2))
        audio = clean + n
    out = np.clip(np.round(audio), -32768, 32767).astype(np.int16)
    return Mixture(out, truth, segments, snr_db)


def _noise(kind: str, n: int, rng: np.random.Generator) -> npt.NDArray[np.float64]:
    white = rng.standard_normal(n)
    if kind == "white":
        return white
    if kind == "pink":
        spectrum = np.fft.rfft(white)
        f = np.fft.rfftfreq(n)
        f[0] = f[1]
        return np.asarray(np.fft.irfft(spectrum / np.sqrt(f), n), dtype=np.float64)
    # A 50 Hz mains hum with harmonics, plus a little white noise.
    t = np.arange(n) / SAMPLE_RATE
    hum = sum(np.sin(2 * np.pi * 50 * k * t) / k for k in range(1, 6))
    return np.asarray(hum + 0.1 * white, dtype=np.float64)


def scores_to_grid(scores: npt.NDArray[np.float64], frame_samples: int, n_grid: int, threshold: float) -> BoolArray:
    """Frame decisions (score >= threshold) resampled onto the 10 ms grid."""
    frame_s = frame_samples / SAMPLE_RATE
    centers = (np.arange(n_grid) + 0.5) * GRID_S
    idx = np.minimum((centers / frame_s).astype(int), len(scores) - 1)
    out = scores[idx] >= threshold
    out[centers >= len(scores) * frame_s] = False
    return np.asarray(out, dtype=np.bool_)


def segments_to_grid(segments: Sequence[Segment], n_grid: int) -> BoolArray:
    out = np.zeros(n_grid, dtype=np.bool_)
    centers = (np.arange(n_grid) + 0.5) * GRID_S
    for s in segments:
        out |= (centers >= s.start) & (centers < s.end)
    return out


@dataclass(frozen=True)
class Scores:
    precision: float
    recall: float

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 0.0 if p + r == 0 else 2 * p * r / (p + r)


def precision_recall(predicted: BoolArray, truth: BoolArray) -> Scores:
    n = min(len(predicted), len(truth))
    p, t = predicted[:n], truth[:n]
    tp = int(np.sum(p & t))
    fp = int(np.sum(p & ~t))
    fn = int(np.sum(~p & t))
    precision = tp / (tp + fp) if tp + fp else 1.0
    recall = tp / (tp + fn) if tp + fn else 1.0
    return Scores(precision, recall)


@dataclass(frozen=True)
class Evaluation:
    frames: Scores
    """Raw per-frame decisions against the truth."""
    segments: Scores
    """Hangover-smoothed segments against the truth (pauses inside a sentence count as non-speech
    in the truth, so the hangover costs some precision by design)."""
    found: list[Segment]
    utterances_hit: int
    """Utterances found as exactly one segment that covers no other utterance."""


def evaluate(
    detector: FrameDetector, mixture: Mixture, params: SegmenterParams, *, threshold: float = 0.5
) -> Evaluation:
    scores = frame_scores(detector, mixture.audio)
    n_grid = len(mixture.truth)
    frames = precision_recall(scores_to_grid(scores, detector.frame_samples, n_grid, threshold), mixture.truth)
    found = segments_from_scores(scores, detector.frame_samples / SAMPLE_RATE, params)
    segs = precision_recall(segments_to_grid(found, n_grid), mixture.truth)

    def overlaps(a: Segment, b: Segment) -> bool:
        return a.start < b.end and a.end > b.start

    hit = 0
    for u in mixture.utterances:
        mine = [s for s in found if overlaps(s, u)]
        if len(mine) == 1 and sum(overlaps(mine[0], other) for other in mixture.utterances) == 1:
            hit += 1
    return Evaluation(frames, segs, found, hit)
