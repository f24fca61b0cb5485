"""The contract suite: what every implementation of a HAL interface must do.

Each ``*Contract`` class holds the tests for one interface. An implementation's test module
subclasses it (``class TestMyServos(ServosContract)``) and overrides ``make_device`` (and the
stimulus hooks of input devices), so fakes and real drivers on emulated transports are held to the
same behaviour, including the same table of bad inputs refused with the same HAL errors
(:mod:`mini_hw.testing.inputs`). Needs pytest; imports nothing from the drivers or the fakes.
"""

from mini_hw.testing.actuator_contracts import EyesContract, LedsContract, ServosContract
from mini_hw.testing.device_contract import BadInput, DeviceContract, EdgeInput
from mini_hw.testing.dialogue_contracts import SpeakerContract, TabletContract
from mini_hw.testing.sensor_contracts import CameraContract, TouchContract, VoiceContract

__all__ = [
    "BadInput",
    "CameraContract",
    "DeviceContract",
    "EdgeInput",
    "EyesContract",
    "LedsContract",
    "ServosContract",
    "SpeakerContract",
    "TabletContract",
    "TouchContract",
    "VoiceContract",
]
