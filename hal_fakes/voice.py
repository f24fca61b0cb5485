"""Fake voice activity detector: the test (or the simulated user) says when speech starts and ends."""

from __future__ import annotations

from hal_fakes.base import FakeDevice
from hal_fakes.faults import FakeParams
from mini_hw.devices.voice import VoiceActivity, VoiceEvent, VoiceEventKind
from mini_hw.events import EventQueue


class FakeVoiceActivity(FakeDevice, VoiceActivity):
    Params = FakeParams

    def _open(self) -> None:
        super()._open()
        self._speech = False
        self._events: EventQueue[VoiceEvent] = EventQueue()

    # -- what the world does ---------------------------------------------------------------
    def start_speech(self) -> None:
        """Someone starts speaking now (ignored while frozen or already speaking)."""
        self._require_open()
        if self.frozen or self._speech:
            return
        self._speech = True
        self._events.put(VoiceEvent(VoiceEventKind.SPEECH_STARTED, self.clock.now()))

    def end_speech(self) -> None:
        """The speaker stops (ignored while frozen or already silent)."""
        self._require_open()
        if self.frozen or not self._speech:
            return
        self._speech = False
        self._events.put(VoiceEvent(VoiceEventKind.SPEECH_ENDED, self.clock.now()))

    # -- the interface ---------------------------------------------------------------------
    def _is_speech(self) -> bool:
        self._check_fault("is_speech")
        return self._speech

    def _poll_events(self) -> list[VoiceEvent]:
        self._check_fault("poll_events")
        return self._events.drain()
