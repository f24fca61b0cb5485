"""In-memory fakes of every Mini device, scriptable and deterministic on a simulated clock.

Every fake keeps a :class:`~hal_fakes.recorder.CommandLog` of what it was told (``.commands``),
offers injection methods for what the world does (touches, speech, frames, tablet choices), and
fault injection (``inject_fault("timeout" | "disconnect" | "frozen")``) that makes it raise the
errors a real driver raises. No state lives at class or module level. Every argument is checked
by the HAL interface before a fake sees it, so a fake refuses exactly what a real driver refuses.
:class:`FakeRobot` (from :func:`fake_robot`, and the pytest plugin's ``fake_robot`` fixture) is a
robot typed with the fake classes.
"""

from hal_fakes.camera import FakeCamera
from hal_fakes.eyes import FakeEyes
from hal_fakes.leds import FakeLeds
from hal_fakes.recorder import Command, CommandLog
from hal_fakes.robot import FakeRobot, fake_robot
from hal_fakes.servos import FakeServos
from hal_fakes.speaker import FakeSpeaker
from hal_fakes.tablet import FakeTablet
from hal_fakes.touch import FakeTouchSensors
from hal_fakes.voice import FakeVoiceActivity

__all__ = [
    "Command",
    "CommandLog",
    "FakeCamera",
    "FakeEyes",
    "FakeLeds",
    "FakeRobot",
    "FakeServos",
    "FakeSpeaker",
    "FakeTablet",
    "FakeTouchSensors",
    "FakeVoiceActivity",
    "fake_robot",
]
