"""The microphone drivers through their real capture path, with an injected input stream."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from drivers.audio.evaluation import mix
from drivers.audio.microphone import SileroParams, SileroVoiceActivity, WebRtcParams, WebRtcVoiceActivity
from drivers.audio.vad import SAMPLE_RATE
from drivers.audio.wav import Int16Array
from mini_hw.clock import MonotonicClock, SimulatedClock
from mini_hw.config import parse_config
from mini_hw.devices.voice import VoiceEventKind
from mini_hw.errors import DeviceInitError, DeviceOperationError, DeviceTimeoutError
from mini_hw.params import ParamError, build_params
from mini_hw.testing.contract import VoiceContract
from tests.drivers.audio.conftest import StreamFactory, ThreadedInputStream, needs_silero

STARTED, ENDED = VoiceEventKind.SPEECH_STARTED, VoiceEventKind.SPEECH_ENDED


@pytest.fixture
def clock() -> SimulatedClock:
    return SimulatedClock(100.0)


@pytest.fixture
def factory(clock: SimulatedClock) -> StreamFactory:
    return StreamFactory(clock)


@pytest.fixture
def mic(clock: SimulatedClock, factory: StreamFactory) -> Iterator[WebRtcVoiceActivity]:
    dev = WebRtcVoiceActivity(WebRtcParams(aggressiveness=3), clock=clock, stream_factory=factory)
    factory.sync = dev.wait_idle
    dev.open()
    try:
        yield dev
    finally:
        dev.close()


def test_stream_is_opened_at_16k_mono_with_30ms_blocks(mic: WebRtcVoiceActivity, factory: StreamFactory) -> None:
    stream = factory.last
    assert stream.active and stream.blocksize == 480
    mic.close()
    assert stream.closed and not stream.active


def test_speech_events_are_stamped_on_the_robot_clock(
    mic: WebRtcVoiceActivity, factory: StreamFactory, clock: SimulatedClock, utterances: list[Int16Array]
) -> None:
    m = mix(utterances[:2], snr_db=20.0, lead_s=1.0, gap_s=2.0, seed=2)
    t0 = clock.now()
    factory.last.feed(m.audio)
    assert mic.wait_idle()
    events = mic.poll_events()
    assert [e.kind for e in events] == [STARTED, ENDED, STARTED, ENDED]
    for (start, end), u in zip(zip(events[::2], events[1::2], strict=True), m.utterances, strict=True):
        assert start.timestamp - t0 == pytest.approx(u.start, abs=0.1)
        assert end.timestamp - t0 == pytest.approx(u.end, abs=0.15)
    assert mic.is_speech is False
    assert mic.stats.dropped_blocks == 0 and mic.stats.frames == len(m.audio) // 480


def test_is_speech_during_a_sentence(
    mic: WebRtcVoiceActivity, factory: StreamFactory, utterances: list[Int16Array]
) -> None:
    factory.last.feed_silence(0.5)
    factory.last.feed(utterances[0][:SAMPLE_RATE])
    assert mic.wait_idle()
    assert mic.is_speech is True
    assert [e.kind for e in mic.poll_events()] == [STARTED]


def test_no_audio_marks_the_microphone_unhealthy_until_it_returns(
    mic: WebRtcVoiceActivity, factory: StreamFactory, clock: SimulatedClock
) -> None:
    assert mic.health().ok
    clock.advance(1.5)
    health = mic.health()
    assert not health.ok and "no audio" in health.detail
    faults = mic.poll_faults()
    assert len(faults) == 1 and isinstance(faults[0].error, DeviceTimeoutError)
    factory.last.feed_silence(0.1)
    assert mic.wait_idle()
    assert mic.health().ok
    assert [f.recovered for f in mic.poll_faults()] == [True]


def test_a_stopped_stream_is_unhealthy(mic: WebRtcVoiceActivity, factory: StreamFactory) -> None:
    factory.last.active = False
    assert "stopped" in mic.health().detail


def test_full_queue_drops_blocks_and_counts_them(clock: SimulatedClock, factory: StreamFactory) -> None:
    dev = WebRtcVoiceActivity(WebRtcParams(queue_s=0.03), clock=clock, stream_factory=factory)
    with dev:
        # Hold the VAD thread so the one-block queue fills up.
        with dev._lock:
            factory.last.feed_silence(0.3)
        assert dev.wait_idle()
        assert dev.stats.dropped_blocks > 0
        assert dev.stats.blocks + dev.stats.dropped_blocks == factory.last.fed
        factory.last.feed_silence(0.06)  # the next block after a loss re-anchors the stream time
        assert dev.wait_idle()
        assert dev.stats.reanchors == 1


def test_a_failure_in_the_vad_thread_reaches_the_caller(mic: WebRtcVoiceActivity, factory: StreamFactory) -> None:
    def broken(frame: Any) -> float:
        raise RuntimeError("detector exploded")

    mic.detector.score = broken  # type: ignore[method-assign]
    factory.last.feed_silence(0.1)
    with pytest.raises(DeviceOperationError, match="detector exploded"):
        for _ in range(1000):
            mic.wait_idle(0.01)
            mic.poll_events()
    assert not mic.health().ok
    assert any("detector exploded" in str(f.error) for f in mic.poll_faults())


def test_threaded_stream_on_the_wall_clock(utterances: list[Int16Array]) -> None:
    """The callback runs on another thread, as PortAudio's does."""
    m = mix(utterances[2:3], snr_db=20.0, lead_s=0.5, gap_s=1.0, seed=9)
    streams: list[ThreadedInputStream] = []

    def make(**kwargs: Any) -> ThreadedInputStream:
        stream = ThreadedInputStream(**kwargs)
        stream.recording = m.audio
        streams.append(stream)
        return stream

    dev = WebRtcVoiceActivity(WebRtcParams(), clock=MonotonicClock(), stream_factory=make)
    with dev:
        streams[0].join()
        assert dev.wait_idle()
        assert [e.kind for e in dev.poll_events()] == [STARTED, ENDED]


def test_stream_open_failure_is_an_init_error(clock: SimulatedClock) -> None:
    dev = WebRtcVoiceActivity(
        clock=clock, stream_factory=StreamFactory(fail=ValueError("No input device matching 'usb'"))
    )
    with pytest.raises(DeviceInitError, match="cannot open the microphone .*No input device"):
        dev.open()
    assert not dev.is_open


def test_without_a_sound_card_open_says_so() -> None:
    """The real PortAudio path on a machine without an input device (this CI machine)."""
    try:
        import sounddevice as sd
    except OSError:
        pytest.skip("the PortAudio library is not installed (apt install libportaudio2)")
    try:
        sd.query_devices(kind="input")
    except (ValueError, sd.PortAudioError):
        pass
    else:
        pytest.skip("this machine has an audio input device")
    dev = WebRtcVoiceActivity(WebRtcParams(device="no-such-mic"))
    with pytest.raises(DeviceInitError, match="no audio input device"):
        dev.open()


def test_params_are_checked() -> None:
    with pytest.raises(ParamError, match="aggressiveness"):
        build_params(WebRtcParams, {"aggressiveness": 7})
    with pytest.raises(ParamError, match="frame_ms"):
        build_params(WebRtcParams, {"frame_ms": 25})
    assert build_params(WebRtcParams, {"device": 3}).device == 3
    assert build_params(SileroParams, {"threshold": 0.6}).segmenter().threshold == 0.6


def test_config_selects_the_backend() -> None:
    cfg = parse_config({"voice": {"driver": "silero", "threshold": 0.4, "end_hangover_ms": 400}})
    assert cfg.devices["voice"].driver_class is SileroVoiceActivity
    cfg = parse_config({"voice": {"driver": "webrtcvad", "aggressiveness": 1}})
    assert cfg.devices["voice"].driver_class is WebRtcVoiceActivity


@needs_silero
def test_silero_driver_on_noisy_speech(
    clock: SimulatedClock, factory: StreamFactory, utterances: list[Int16Array]
) -> None:
    m = mix(utterances[:2], snr_db=5.0, noise="pink", lead_s=1.0, seed=7)
    dev = SileroVoiceActivity(SileroParams(), clock=clock, stream_factory=factory)
    factory.sync = dev.wait_idle
    with dev:
        assert factory.last.blocksize == 512
        factory.last.feed(m.audio)
        assert dev.wait_idle()
        assert [e.kind for e in dev.poll_events()] == [STARTED, ENDED, STARTED, ENDED]


class _ContractMic:
    """Shared contract plumbing: a scripted stream, speech from espeak-ng."""

    speech: Int16Array

    @pytest.fixture(autouse=True)
    def _speech(self, utterances: list[Int16Array]) -> None:
        self.speech = utterances[0]
        self.clock = SimulatedClock()
        self.factory = StreamFactory(self.clock)

    def start_speech(self, device: Any) -> None:
        self.factory.last.feed_silence(0.3)
        self.factory.last.feed(self.speech[:SAMPLE_RATE])

    def end_speech(self, device: Any) -> None:
        self.factory.last.feed_silence(1.0)

    def wait_for_events(self, device: Any) -> None:
        assert device.wait_idle()
        self.advance(device, 0.1)


class TestWebRtcContract(_ContractMic, VoiceContract):
    def make_device(self) -> WebRtcVoiceActivity:
        dev = WebRtcVoiceActivity(WebRtcParams(), clock=self.clock, stream_factory=self.factory)
        self.factory.sync = dev.wait_idle
        return dev


@needs_silero
class TestSileroContract(_ContractMic, VoiceContract):
    def make_device(self) -> SileroVoiceActivity:
        dev = SileroVoiceActivity(SileroParams(), clock=self.clock, stream_factory=self.factory)
        self.factory.sync = dev.wait_idle
        return dev


ASOUNDRC = """
pcm.nullmic {
    type null
    hint { show on description "Silent null microphone for tests" }
}
"""

REAL_CAPTURE = """
import json, threading
from drivers.audio.microphone import WebRtcParams, WebRtcVoiceActivity
dev = WebRtcVoiceActivity(WebRtcParams(device="nullmic", queue_s=0.3))
dev.open()
pause = threading.Event()
for _ in range(500):
    if dev.stats.blocks >= 50:
        break
    pause.wait(0.01)
result = {"blocks": dev.stats.blocks, "frames": dev.stats.frames, "dropped": dev.stats.dropped_blocks,
          "healthy": dev.health().ok, "kinds": sorted({e.kind.value for e in dev.poll_events()})}
dev.close()
print(json.dumps(result))
"""


def test_real_portaudio_capture_on_an_alsa_null_device(tmp_path: Path) -> None:
    """The real sounddevice.InputStream on ALSA's null PCM. That device delivers whatever is in its
    buffer (not silence) as fast as ALSA can, so this checks the plumbing only: PortAudio calls the
    driver's callback, blocks reach the VAD thread and are analysed, the flood is absorbed by
    dropping (and counting) blocks, and the device stays healthy."""
    try:
        import sounddevice  # noqa: F401
    except OSError:
        pytest.skip("the PortAudio library is not installed (apt install libportaudio2)")
    (tmp_path / ".asoundrc").write_text(ASOUNDRC)
    env = {**os.environ, "HOME": str(tmp_path)}
    root = Path(__file__).resolve().parents[3]
    done = subprocess.run(
        [sys.executable, "-c", REAL_CAPTURE], env=env, cwd=root, capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["healthy"] is True
    assert result["blocks"] >= 50 and result["frames"] == result["blocks"]
    assert set(result["kinds"]) <= {"speech_started", "speech_ended"}
