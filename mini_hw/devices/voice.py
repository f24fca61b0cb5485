"""Voice activity detection on Mini's microphone."""

from __future__ import annotations

import abc
import enum
from collections.abc import Callable
from dataclasses import dataclass

from mini_hw import telemetry
from mini_hw.clock import deadline
from mini_hw.device import Device
from mini_hw.devices.checks import check_number, check_optional_timeout
from mini_hw.events import wait_for_event


class VoiceEventKind(enum.StrEnum):
    SPEECH_STARTED = "speech_started"
    SPEECH_ENDED = "speech_ended"


@dataclass(frozen=True)
class VoiceEvent:
    """Someone started or stopped speaking; ``timestamp`` in clock seconds."""

    kind: VoiceEventKind
    timestamp: float


VoiceCallback = Callable[[VoiceEvent], None]


class VoiceActivity(Device):
    """Tells whether someone is speaking near the robot (not what they say).

    gpiozero-style helpers: :meth:`wait_for_speech` blocks (on the injected clock) until speech
    starts; :attr:`when_speech_started` / :attr:`when_speech_ended` are called with each event as
    it is polled (in the thread that polls).
    """

    kind = "voice"
    when_speech_started: VoiceCallback | None = None
    when_speech_ended: VoiceCallback | None = None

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
        if events and (self.when_speech_started is not None or self.when_speech_ended is not None):
            for e in events:
                started = e.kind is VoiceEventKind.SPEECH_STARTED
                callback = self.when_speech_started if started else self.when_speech_ended
                if callback is not None:
                    callback(e)
        return events

    def wait_for_speech(self, timeout: float | None = None, poll_s: float = 0.02) -> VoiceEvent | None:
        """Wait until speech starts; returns its event, or None when ``timeout`` seconds passed
        first (``None``: wait forever). Events polled while waiting are consumed."""
        timeout = check_optional_timeout(self.name, "timeout", timeout)
        poll_s = check_number(self.name, "poll_s", poll_s, 0.0, low_open=True)
        self._require_open()
        started = VoiceEventKind.SPEECH_STARTED
        return wait_for_event(self.clock, self.poll_events, lambda e: e.kind is started,
                              deadline(self.clock, timeout), poll_s)  # fmt: skip

    @abc.abstractmethod
    def _is_speech(self) -> bool: ...

    @abc.abstractmethod
    def _poll_events(self) -> list[VoiceEvent]: ...
