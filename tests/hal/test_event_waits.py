"""gpiozero-style waits and callbacks on the event devices (touch pads, voice activity)."""

from __future__ import annotations

import pytest

from hal_fakes.touch import FakeTouchSensors
from hal_fakes.voice import FakeVoiceActivity
from mini_hw.clock import SimulatedClock
from mini_hw.devices import VoiceEvent
from mini_hw.errors import InvalidCommandError


def test_wait_for_touch_returns_the_touch_or_none_after_the_timeout() -> None:
    clock = SimulatedClock(10.0)
    with FakeTouchSensors(clock=clock) as touch:
        assert touch.wait_for_touch(timeout=2.0) is None
        assert clock.now() == pytest.approx(12.0, abs=0.05)
        touch.touch("belly")
        touch.release("belly")
        touch.touch("head")
        event = touch.wait_for_touch(timeout=1.0, pad="head")
        assert event is not None and event.pad == "head" and event.touched
        with pytest.raises(InvalidCommandError, match="pad"):
            touch.wait_for_touch(1.0, pad="nose")
        with pytest.raises(InvalidCommandError, match="timeout"):
            touch.wait_for_touch(float("nan"))
        with pytest.raises(InvalidCommandError, match="timeout"):
            touch.wait_for_touch("soon")  # type: ignore[arg-type]


def test_when_touched_and_when_released_are_called_as_events_are_polled() -> None:
    seen: list[tuple[str, str]] = []
    with FakeTouchSensors(clock=SimulatedClock()) as touch:
        touch.when_touched = lambda e: seen.append(("touched", e.pad))
        touch.when_released = lambda e: seen.append(("released", e.pad))
        touch.tap("head")
        assert seen == []  # nothing until somebody polls
        touch.poll_events()
    assert seen == [("touched", "head"), ("released", "head")]


def test_voice_waits_and_callbacks() -> None:
    clock = SimulatedClock()
    started: list[VoiceEvent] = []
    ended: list[VoiceEvent] = []
    with FakeVoiceActivity(clock=clock) as voice:
        assert voice.wait_for_speech(timeout=0.5) is None
        voice.when_speech_started = started.append
        voice.when_speech_ended = ended.append
        voice.start_speech()
        event = voice.wait_for_speech(timeout=1.0)
        assert event is not None and started == [event]
        voice.end_speech()
        voice.poll_events()
        assert len(ended) == 1
        with pytest.raises(InvalidCommandError):
            voice.wait_for_speech(-1.0)
