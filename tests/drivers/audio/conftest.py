"""Fixtures for the audio tests: speech synthesised with espeak-ng, and an injectable input stream."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from drivers.audio.evaluation import espeak_available, synthesize
from drivers.audio.vad import SAMPLE_RATE
from drivers.audio.wav import Int16Array
from mini_hw.clock import Clock, SimulatedClock

needs_espeak = pytest.mark.skipif(not espeak_available(), reason="espeak-ng is not installed (apt install espeak-ng)")

SENTENCES = [
    ("Hello, is anybody out there? Would you like to play a game with me?", "en-us"),
    ("Hola, ¿alguien quiere jugar conmigo? Me aburro mucho.", "es"),
    ("Touch my head and I will tell you a story.", "en-us"),
    ("Muy bien, ahora es tu turno.", "es"),
]


@pytest.fixture(scope="session")
def utterances() -> list[Int16Array]:
    if not espeak_available():
        pytest.skip("espeak-ng is not installed (apt install espeak-ng)")
    return [synthesize(text, voice) for text, voice in SENTENCES]


def have_silero() -> bool:
    try:
        from drivers.audio.vad import silero_model_path

        silero_model_path()
        import onnxruntime  # noqa: F401
    except ImportError:
        return False
    return True


needs_silero = pytest.mark.skipif(not have_silero(), reason="silero-vad / onnxruntime not installed (extra [silero])")


class ScriptedInputStream:
    """Stands in for ``sounddevice.InputStream``: same constructor, same callback contract.

    The test pushes audio with :meth:`feed`; it is cut into ``blocksize`` blocks and handed to the
    driver's callback exactly as PortAudio would, with ``indata`` shaped (frames, channels) int16.
    On a :class:`SimulatedClock` each block first advances the clock by its duration, as real time
    passes while a sound card records.
    """

    instances: list[ScriptedInputStream]

    def __init__(
        self,
        *,
        samplerate: float,
        channels: int,
        dtype: str,
        blocksize: int,
        device: Any,
        latency: Any,
        callback: Callable[..., None],
        clock: Clock | None = None,
        sync: Callable[[], Any] | None = None,
    ) -> None:
        assert (samplerate, channels, dtype) == (SAMPLE_RATE, 1, "int16")
        self.blocksize = blocksize
        self.callback = callback
        self.device = device
        self.clock = clock
        self.active = False
        self.closed = False
        self.status: Any = None
        self.fed = 0
        self.sync = sync
        """Called every 20 blocks: lets the consumer keep up, as it does with a real-time card."""

    def start(self) -> None:
        self.active = True

    def stop(self) -> None:
        self.active = False

    def close(self) -> None:
        self.closed = True

    def feed(self, samples: Int16Array) -> None:
        assert self.active, "the driver did not start the stream"
        n = self.blocksize
        for start in range(0, len(samples) - n + 1, n):
            if isinstance(self.clock, SimulatedClock):
                self.clock.advance(n / SAMPLE_RATE)
            block = samples[start : start + n].reshape(-1, 1)
            self.callback(block, n, None, self.status)
            self.fed += 1
            if self.sync is not None and self.fed % 20 == 0:
                self.sync()

    def feed_silence(self, seconds: float) -> None:
        self.feed(np.zeros(int(seconds * SAMPLE_RATE), dtype=np.int16))


class StreamFactory:
    """Records the streams a driver opens (a driver opens one per open())."""

    def __init__(self, clock: Clock | None = None, fail: Exception | None = None) -> None:
        self.clock = clock
        self.fail = fail
        self.streams: list[ScriptedInputStream] = []
        self.sync: Callable[[], Any] | None = None

    def __call__(self, **kwargs: Any) -> ScriptedInputStream:
        if self.fail is not None:
            raise self.fail
        stream = ScriptedInputStream(clock=self.clock, sync=self.sync, **kwargs)
        self.streams.append(stream)
        return stream

    @property
    def last(self) -> ScriptedInputStream:
        return self.streams[-1]


class ThreadedInputStream(ScriptedInputStream):
    """Calls the callback from its own thread (like PortAudio) with a prepared recording."""

    recording: Int16Array = np.zeros(0, dtype=np.int16)

    speedup = 8.0
    """Blocks come this many times faster than real time (PortAudio's pace, compressed)."""

    def start(self) -> None:
        super().start()
        pause = threading.Event()
        self.sync = lambda: pause.wait(20 * self.blocksize / SAMPLE_RATE / self.speedup)
        self._thread = threading.Thread(target=self.feed, args=(self.recording,), daemon=True)
        self._thread.start()

    def join(self) -> None:
        self._thread.join(10)
