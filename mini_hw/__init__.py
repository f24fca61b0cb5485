"""mini-hw: the hardware-abstraction layer of Mini, a desktop social robot.

``Robot.from_config(path)`` builds the robot from a TOML file; with no file every device is an
in-memory fake from :mod:`hal_fakes`. Device interfaces live in :mod:`mini_hw.devices`.
"""

from mini_hw.clock import Clock, MonotonicClock, SimulatedClock
from mini_hw.config import RobotConfig, load_config, parse_config
from mini_hw.device import Device, DeviceHealth
from mini_hw.errors import (
    ConfigError,
    DeviceClosedError,
    DeviceDisconnectedError,
    DeviceInitError,
    DeviceOperationError,
    DeviceTimeoutError,
    DriverUnavailableError,
    FrameError,
    HalError,
    InvalidArgumentTypeError,
    InvalidCommandError,
    JointLimitError,
    NotSupportedError,
)
from mini_hw.events import EventQueue, FaultEvent
from mini_hw.robot import Robot

__version__ = "0.1.0"

__all__ = [
    "Clock",
    "ConfigError",
    "Device",
    "DeviceClosedError",
    "DeviceDisconnectedError",
    "DeviceHealth",
    "DeviceInitError",
    "DeviceOperationError",
    "DeviceTimeoutError",
    "DriverUnavailableError",
    "EventQueue",
    "FaultEvent",
    "FrameError",
    "HalError",
    "InvalidArgumentTypeError",
    "InvalidCommandError",
    "JointLimitError",
    "MonotonicClock",
    "NotSupportedError",
    "Robot",
    "RobotConfig",
    "SimulatedClock",
    "load_config",
    "parse_config",
]
