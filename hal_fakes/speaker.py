"""Fake speaker: logs what it says and plays, and is busy for as long as a real one would be."""

from __future__ import annotations

from dataclasses import dataclass, field

from hal_fakes.base import FakeDevice
from hal_fakes.faults import FakeParams
from mini_hw.devices.speaker import Speaker


@dataclass(frozen=True)
class FakeSpeakerParams(FakeParams):
    """How long speech and sounds last, in clock seconds."""

    words_per_minute: float = 150.0
    min_utterance_s: float = 0.6
    sound_durations: dict[str, float] = field(default_factory=lambda: {"snore": 3.0})
    default_sound_s: float = 2.0

    def __post_init__(self) -> None:
        if self.words_per_minute <= 0:
            raise ValueError(f"words_per_minute must be > 0, got {self.words_per_minute}")
        if self.default_sound_s < 0 or self.min_utterance_s < 0:
            raise ValueError("durations must be >= 0")


class FakeSpeaker(FakeDevice, Speaker):
    Params = FakeSpeakerParams

    def _open(self) -> None:
        super()._open()
        self.said: list[tuple[float, str, str | None]] = []
        self.played: list[tuple[float, str]] = []
        self._busy_until = self.clock.now()

    def utterance_duration(self, text: str) -> float:
        """Seconds it takes to say ``text`` at the configured speaking rate."""
        words = max(1, len(text.split()))
        return max(self.params.min_utterance_s, words * 60.0 / self.params.words_per_minute)

    def _say(self, text: str, language: str | None) -> None:
        self._record("say", text=text, language=language)
        now = self.clock.now()
        self.said.append((now, text, language))
        self._busy_until = now + self.utterance_duration(text)

    def _play(self, sound: str) -> None:
        self._record("play", sound=sound)
        now = self.clock.now()
        self.played.append((now, sound))
        self._busy_until = now + self.params.sound_durations.get(sound, self.params.default_sound_s)

    def _is_busy(self) -> bool:
        self._check_fault("is_busy")
        return self.clock.now() < self._busy_until

    def _stop(self) -> None:
        self._record("stop")
        self._busy_until = self.clock.now()
