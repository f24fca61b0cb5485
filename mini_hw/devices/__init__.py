"""One interface per device of Mini. No I/O here: drivers and fakes implement these."""

from mini_hw.devices.camera import Camera, CameraInfo, RGBDFrame, validate_frame
from mini_hw.devices.eyes import (
    EYE_SIDES,
    SCREEN_SIZE,
    Circle,
    Clear,
    Expression,
    Eyes,
    EyeSide,
    Line,
    Rectangle,
    Shape,
)
from mini_hw.devices.leds import MOUTH_LEDS, OFF, RGB, CheekSide, Leds, LedState
from mini_hw.devices.servos import (
    DEFAULT_JOINTS,
    JOINT_NAMES,
    JointCommand,
    JointConfig,
    ServoParams,
    Servos,
    plan_move,
)
from mini_hw.devices.speaker import Speaker, SpeakerInfo
from mini_hw.devices.tablet import (
    ImageContent,
    MenuContent,
    QuestionContent,
    Tablet,
    TabletContent,
    TabletEvent,
    TabletEventKind,
    TabletInfo,
    TextContent,
    VideoContent,
)
from mini_hw.devices.touch import DEFAULT_PADS, TouchEvent, TouchParams, TouchSensors
from mini_hw.devices.voice import VoiceActivity, VoiceEvent, VoiceEventKind

DEVICE_KINDS: dict[str, type] = {
    "camera": Camera,
    "touch": TouchSensors,
    "voice": VoiceActivity,
    "leds": Leds,
    "eyes": Eyes,
    "servos": Servos,
    "tablet": Tablet,
    "speaker": Speaker,
}
"""Every device slot of the robot and the interface a driver for it must implement."""

__all__ = [
    "DEFAULT_JOINTS",
    "DEFAULT_PADS",
    "DEVICE_KINDS",
    "EYE_SIDES",
    "JOINT_NAMES",
    "MOUTH_LEDS",
    "OFF",
    "RGB",
    "SCREEN_SIZE",
    "Camera",
    "CameraInfo",
    "CheekSide",
    "Circle",
    "Clear",
    "Expression",
    "EyeSide",
    "Eyes",
    "ImageContent",
    "JointCommand",
    "JointConfig",
    "LedState",
    "Leds",
    "Line",
    "MenuContent",
    "QuestionContent",
    "RGBDFrame",
    "Rectangle",
    "ServoParams",
    "Servos",
    "Shape",
    "Speaker",
    "SpeakerInfo",
    "Tablet",
    "TabletContent",
    "TabletEvent",
    "TabletEventKind",
    "TabletInfo",
    "TextContent",
    "TouchEvent",
    "TouchParams",
    "TouchSensors",
    "VideoContent",
    "VoiceActivity",
    "VoiceEvent",
    "VoiceEventKind",
    "plan_move",
    "validate_frame",
]
