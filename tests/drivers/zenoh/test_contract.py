"""The contract suite passes for the zenoh driver against fakes served by another process."""

from __future__ import annotations

from typing import Any

import pytest

from drivers.zenoh.inputs import ZenohCamera, ZenohTablet, ZenohTouchSensors, ZenohVoiceActivity
from drivers.zenoh.outputs import ZenohEyes, ZenohLeds, ZenohServos, ZenohSpeaker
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
from tests.drivers.zenoh.served import ServedRobot


class Served:
    """Gives each test the module's served robot; devices reach it over loopback."""

    served: ServedRobot
    driver: type

    @pytest.fixture(autouse=True)
    def _use_served(self, served: ServedRobot) -> None:
        self.served = served

    def make_device(self) -> Any:
        return self.driver(self.served.params(), name=self.driver.kind)

    def wait_for_events(self, device: Any) -> None:
        device.sync_events()

    def sent_count(self, device: Any) -> int | None:
        """Commands this client sent: a bad argument must be refused here, before the wire."""
        return int(device.commands_sent)


class TestZenohCamera(Served, CameraContract):
    driver = ZenohCamera


class TestZenohTouch(Served, TouchContract):
    driver = ZenohTouchSensors

    def press(self, device: Any, pad: str) -> None:
        self.served.world("touch", "touch", pad)

    def release(self, device: Any, pad: str) -> None:
        self.served.world("touch", "release", pad)


class TestZenohVoice(Served, VoiceContract):
    driver = ZenohVoiceActivity

    def start_speech(self, device: Any) -> None:
        self.served.world("voice", "start_speech")

    def end_speech(self, device: Any) -> None:
        self.served.world("voice", "end_speech")


class TestZenohLeds(Served, LedsContract):
    driver = ZenohLeds


class TestZenohEyes(Served, EyesContract):
    driver = ZenohEyes


class TestZenohServos(Served, ServosContract):
    driver = ZenohServos


class TestZenohTablet(Served, TabletContract):
    driver = ZenohTablet

    def choose(self, device: Any, index: int) -> None:
        self.served.world("tablet", "choose", index)


class TestZenohSpeaker(Served, SpeakerContract):
    driver = ZenohSpeaker
