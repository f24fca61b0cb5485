"""Voice activity detection on Mini's microphone."""

from __future__ import annotations

import abc
import enum
from dataclasses import dataclass

from mini_hw import telemetry
from mini_hw.device import Device


class VoiceEventKind(enum.StrEnum):
    SPEECH_STARTED = "speech_started"
    SPEECH_ENDED = "speech_ended"


@dataclass(frozen=True)
class VoiceEvent:
    """Someone started or stopped speaking; ``timestamp`` in clock seconds."""

    kind: VoiceEventKind
    timestamp: float


class VoiceActivity(Device):
    """Tells whether someone is speaking near the robot (not what they say)."""

    kind = "voice"

    @property
    def is_speech(self) -> bool:
        """True while a speech segment is in progress."""
        self._require_open()
        return self._is_speech()

    def poll_events(self) -> list[VoiceEvent]:
        """Speech start and end events since the last poll, oldest first. Never blocks."""
        self._require_open()
        events = self._poll_events()
        if events and telemetry.VOICE.subscribed:
            now = self.clock.now()
            for e in events:
                telemetry.VOICE.publish(now, {"kind": e.kind.value, "timestamp": e.timestamp})
        return events

    @abc.abstractmethod
    def _is_speech(self) -> bool: ...

    @abc.abstractmethod
    def _poll_events(self) -> list[VoiceEvent]: ...
