"""Voice activity detection on synthesised speech, silence and noise; the segmenter's invariants."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.audio.evaluation import evaluate as evaluate_mixture
from drivers.audio.evaluation import mix, precision_recall, segments_to_grid
from drivers.audio.vad import (
    SAMPLE_RATE,
    Segmenter,
    SegmenterParams,
    SileroDetector,
    WebRtcDetector,
    default_segmenter_params,
    detect_file,
    detect_segments,
    segments_from_scores,
    silero_model_path,
)
from drivers.audio.wav import Int16Array, WavError, read_wav, resample, write_wav
from mini_hw.devices.voice import VoiceEventKind
from tests.drivers.audio.conftest import needs_silero

# -- the segmenter -------------------------------------------------------------------------------


def test_a_sentence_with_pauses_is_one_segment() -> None:
    frame = 0.03
    # 1 s speech, 300 ms pause (between words), 1 s speech, then silence.
    pattern = [0.0] * 10 + [1.0] * 33 + [0.0] * 10 + [1.0] * 33 + [0.0] * 40
    segs = segments_from_scores(np.array(pattern), frame, SegmenterParams(hysteresis=0.0))
    assert len(segs) == 1
    assert segs[0].start == pytest.approx(0.30)
    assert segs[0].end == pytest.approx((10 + 33 + 10 + 33) * frame)


def test_a_long_pause_splits_and_blips_are_dropped() -> None:
    pattern = [1.0] * 20 + [0.0] * 30 + [1.0] * 20 + [0.0] * 30 + [1.0] * 3 + [0.0] * 30
    segs = segments_from_scores(np.array(pattern), 0.03, SegmenterParams(hysteresis=0.0, min_speech_ms=150))
    assert len(segs) == 2


def test_hysteresis_keeps_a_segment_going_below_the_start_threshold() -> None:
    pattern = [0.9] * 10 + [0.4] * 30 + [0.0] * 30
    params = SegmenterParams(threshold=0.5, hysteresis=0.15, min_speech_ms=0)
    segs = segments_from_scores(np.array(pattern), 0.032, params)
    assert len(segs) == 1 and segs[0].end == pytest.approx(40 * 0.032)


@settings(max_examples=150)
@given(
    st.lists(st.floats(0.0, 1.0), max_size=300),
    st.integers(0, 300),
    st.integers(30, 1000),
    st.integers(0, 400),
)
def test_segmenter_events_alternate_and_are_ordered(
    scores: list[float], start_ms: int, end_ms: int, min_ms: int
) -> None:
    params = SegmenterParams(start_ms=start_ms, end_hangover_ms=end_ms, min_speech_ms=min_ms)
    seg = Segmenter(params, 0.03)
    events = []
    for i, s in enumerate(scores):
        events += seg.push(s, i * 0.03)
    events += seg.flush()
    kinds = [e.kind for e in events]
    assert kinds == [VoiceEventKind.SPEECH_STARTED, VoiceEventKind.SPEECH_ENDED] * (len(kinds) // 2)
    stamps = [e.timestamp for e in events]
    assert stamps == sorted(stamps)
    for start, end in zip(stamps[::2], stamps[1::2], strict=True):
        assert end - start >= min_ms / 1000 - 1e-9
    for prev_end, next_start in zip(stamps[1::2], stamps[2::2], strict=False):
        assert next_start >= prev_end
    assert not seg.speaking


def test_segmenter_params_are_validated() -> None:
    with pytest.raises(ValueError, match="threshold"):
        SegmenterParams(threshold=0.0)
    with pytest.raises(ValueError, match="hysteresis"):
        SegmenterParams(threshold=0.3, hysteresis=0.3)


# -- WAV and resampling --------------------------------------------------------------------------


@settings(max_examples=30)
@given(
    values=st.lists(st.integers(-32768, 32767), min_size=1, max_size=500),
    rate=st.sampled_from([8000, 16000, 22050, 44100]),
)
def test_wav_round_trip(values: list[int], rate: int, tmp_path_factory: pytest.TempPathFactory) -> None:
    path = tmp_path_factory.mktemp("wav") / "x.wav"
    data = np.array(values, dtype=np.int16)
    write_wav(path, data, rate)
    back, r = read_wav(path)
    assert r == rate and np.array_equal(back, data)


def test_resampling_keeps_duration_and_a_tone() -> None:
    t = np.arange(22050) / 22050
    tone = (10000 * np.sin(2 * np.pi * 440 * t)).astype(np.int16)
    out = resample(tone, 22050, SAMPLE_RATE)
    assert len(out) == SAMPLE_RATE
    spectrum = np.abs(np.fft.rfft(out.astype(float)))
    assert np.argmax(spectrum) == pytest.approx(440, abs=1)


def test_bad_wav_files_are_named(tmp_path: Path) -> None:
    bad = tmp_path / "notes.wav"
    bad.write_text("not audio")
    with pytest.raises(WavError, match="notes.wav: not a PCM WAV"):
        read_wav(bad)
    with pytest.raises(WavError, match="no such file"):
        read_wav(tmp_path / "missing.wav")


# -- detectors on synthesised speech -------------------------------------------------------------


def test_silence_has_no_speech() -> None:
    silence = np.zeros(3 * SAMPLE_RATE, dtype=np.int16)
    assert detect_segments(silence, SAMPLE_RATE, WebRtcDetector(2)) == []


def test_webrtc_rejects_bad_settings() -> None:
    with pytest.raises(ValueError, match="aggressiveness"):
        WebRtcDetector(4)
    with pytest.raises(ValueError, match="10, 20 or 30"):
        WebRtcDetector(2, frame_ms=25)


@pytest.mark.parametrize("snr_db", [None, 20.0, 10.0])
def test_webrtc_finds_each_sentence_in_moderate_noise(utterances: list[Int16Array], snr_db: float | None) -> None:
    m = mix(utterances, snr_db=snr_db, noise="white", seed=3)
    ev = evaluate_mixture(WebRtcDetector(3), m, default_segmenter_params("webrtcvad"))
    assert ev.utterances_hit == len(utterances), ev.found
    assert ev.frames.recall >= 0.9 and ev.frames.precision >= 0.75, ev.frames


def test_webrtc_is_overwhelmed_by_loud_noise(utterances: list[Int16Array]) -> None:
    """Documented limitation (see docs/performance.md): at 0 dB white noise webrtcvad calls
    everything speech; the test pins that down so a change in behaviour is noticed."""
    m = mix(utterances, snr_db=0.0, noise="white", seed=3)
    ev = evaluate_mixture(WebRtcDetector(3), m, default_segmenter_params("webrtcvad"))
    assert ev.frames.recall > 0.95 and ev.frames.precision < 0.6


def test_segments_agree_with_the_truth_on_the_10ms_grid(utterances: list[Int16Array]) -> None:
    m = mix(utterances[:2], snr_db=20.0, seed=5)
    segs = detect_segments(m.audio, SAMPLE_RATE, WebRtcDetector(3))
    scores = precision_recall(segments_to_grid(segs, len(m.truth)), m.truth)
    assert scores.recall >= 0.95 and scores.precision >= 0.7


SILERO_ONNX_SHA256 = "1a153a22f4509e292a94e67d6f9b85e8deb25b4988682b7e174c65279d8788e3"


def test_silero_model_is_the_copy_shipped_with_mini_hw() -> None:
    import hashlib

    from drivers.audio.vad import BUNDLED_MODELS

    path = silero_model_path()
    assert path == BUNDLED_MODELS / "silero_vad.onnx"
    # The unchanged file of the silero-vad 6.2.3 wheel (see drivers/audio/data/SOURCE.txt).
    assert path.stat().st_size == 2327524
    assert hashlib.sha256(path.read_bytes()).hexdigest() == SILERO_ONNX_SHA256


@needs_silero
@pytest.mark.parametrize(
    ("noise", "snr_db"), [("white", None), ("white", 10.0), ("white", 0.0), ("pink", 5.0), ("hum", 5.0)]
)
def test_silero_finds_each_sentence_even_in_loud_noise(
    utterances: list[Int16Array], noise: str, snr_db: float | None
) -> None:
    m = mix(utterances, snr_db=snr_db, noise=noise, seed=4)  # type: ignore[arg-type]
    ev = evaluate_mixture(SileroDetector(), m, default_segmenter_params("silero"))
    assert ev.utterances_hit == len(utterances), ev.found
    assert ev.frames.recall >= 0.9 and ev.frames.precision >= 0.75, ev.frames


@needs_silero
def test_silero_ignores_noise_alone() -> None:
    rng = np.random.default_rng(0)
    noise = np.clip(rng.normal(0, 2000, 5 * SAMPLE_RATE), -32768, 32767).astype(np.int16)
    assert detect_segments(noise, SAMPLE_RATE, SileroDetector()) == []


def test_detect_file_resamples_any_rate(utterances: list[Int16Array], tmp_path: Path) -> None:
    m = mix(utterances[:1], snr_db=None, lead_s=1.0, gap_s=1.0)
    path = tmp_path / "speech_48k.wav"
    write_wav(path, resample(m.audio, SAMPLE_RATE, 48000), 48000)
    segs = detect_file(path, WebRtcDetector(2))
    assert len(segs) == 1
    assert segs[0].start == pytest.approx(m.utterances[0].start, abs=0.1)
    assert segs[0].end == pytest.approx(m.utterances[0].end, abs=0.15)
