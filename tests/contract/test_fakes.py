"""The fakes pass the contract suite."""

from __future__ import annotations

from typing import Any

from hal_fakes import (
    FakeCamera,
    FakeEyes,
    FakeLeds,
    FakeServos,
    FakeSpeaker,
    FakeTablet,
    FakeTouchSensors,
    FakeVoiceActivity,
)
from mini_hw.clock import SimulatedClock
from mini_hw.testing.contract import (
    CameraContract,
    EyesContract,
    LedsContract,
    ServosContract,
    SpeakerContract,
    TabletContract,
    TouchContract,
    VoiceContract,
)


class TestFakeCamera(CameraContract):
    def make_device(self) -> FakeCamera:
        return FakeCamera(clock=SimulatedClock())


class TestFakeTouch(TouchContract):
    def make_device(self) -> FakeTouchSensors:
        return FakeTouchSensors(clock=SimulatedClock())

    def press(self, device: Any, pad: str) -> None:
        device.touch(pad)

    def release(self, device: Any, pad: str) -> None:
        device.release(pad)


class TestFakeVoice(VoiceContract):
    def make_device(self) -> FakeVoiceActivity:
        return FakeVoiceActivity(clock=SimulatedClock())

    def start_speech(self, device: Any) -> None:
        device.start_speech()

    def end_speech(self, device: Any) -> None:
        device.end_speech()


class TestFakeLeds(LedsContract):
    def make_device(self) -> FakeLeds:
        return FakeLeds(clock=SimulatedClock())


class TestFakeEyes(EyesContract):
    def make_device(self) -> FakeEyes:
        return FakeEyes(clock=SimulatedClock())


class TestFakeServos(ServosContract):
    def make_device(self) -> FakeServos:
        return FakeServos(clock=SimulatedClock())

    def sent_count(self, device: Any) -> int | None:
        return len(device.commands)


class TestFakeTablet(TabletContract):
    def make_device(self) -> FakeTablet:
        return FakeTablet(clock=SimulatedClock())

    def choose(self, device: Any, index: int) -> None:
        device.choose(index)


class TestFakeSpeaker(SpeakerContract):
    def make_device(self) -> FakeSpeaker:
        return FakeSpeaker(clock=SimulatedClock())
