"""Which class implements which driver name.

Built-in drivers are listed here as ``"module:Class"`` strings and imported only when a config asks
for them, so a robot without a CAN adapter never imports python-can. Other packages add drivers
through the entry-point group ``mini_hw.drivers``, with entry names ``"<device>.<driver>"``::

    [project.entry-points."mini_hw.drivers"]
    "servos.herkulex" = "my_pkg.herkulex:HerkulexServos"
"""

from __future__ import annotations

import importlib
import typing
from importlib import metadata

from mini_hw.device import Device
from mini_hw.devices import DEVICE_KINDS
from mini_hw.errors import DriverUnavailableError

ENTRY_POINT_GROUP = "mini_hw.drivers"

BUILTIN_DRIVERS: dict[str, dict[str, str]] = {
    "camera": {"fake": "hal_fakes.camera:FakeCamera"},
    "touch": {"fake": "hal_fakes.touch:FakeTouchSensors", "bodyboard": "drivers.bodyboard.touch:CanTouchSensors"},
    "voice": {
        "fake": "hal_fakes.voice:FakeVoiceActivity",
        "webrtcvad": "drivers.audio.microphone:WebRtcVoiceActivity",
        "silero": "drivers.audio.microphone:SileroVoiceActivity",
    },
    "leds": {"fake": "hal_fakes.leds:FakeLeds", "bodyboard": "drivers.bodyboard.leds:CanLeds"},
    "eyes": {
        "fake": "hal_fakes.eyes:FakeEyes",
        "goldelox": "drivers.goldelox.eyes:GoldeloxEyes",
    },
    "servos": {
        "fake": "hal_fakes.servos:FakeServos",
        "dynamixel": "drivers.dynamixel.servos:DynamixelServos",
    },
    "tablet": {"fake": "hal_fakes.tablet:FakeTablet", "web": "drivers.tablet.web:WebTablet"},
    "speaker": {"fake": "hal_fakes.speaker:FakeSpeaker", "espeak": "drivers.speaker.espeak:EspeakSpeaker"},
}
"""Driver name -> ``module:Class`` for each device kind. Later drivers add their lines here."""


def _entry_point_drivers(kind: str) -> dict[str, str]:
    found: dict[str, str] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        device, _, driver = ep.name.partition(".")
        if device == kind and driver:
            found[driver] = ep.value
    return found


def available_drivers(kind: str) -> dict[str, str]:
    """Every driver name known for ``kind``: built-ins first, then entry points."""
    if kind not in DEVICE_KINDS:
        raise DriverUnavailableError(kind, f"no such device kind (known: {', '.join(DEVICE_KINDS)})")
    drivers = dict(BUILTIN_DRIVERS.get(kind, {}))
    for name, target in _entry_point_drivers(kind).items():
        drivers.setdefault(name, target)
    return drivers


def load_driver(kind: str, driver: str) -> type[Device]:
    """Import and return the class of ``driver`` for device ``kind``.

    Raises :class:`DriverUnavailableError` for an unknown name, a module that fails to import
    (with the import error as cause, never swallowed), or a class of the wrong interface.
    """
    drivers = available_drivers(kind)
    if driver not in drivers:
        raise DriverUnavailableError(kind, f"unknown driver {driver!r} (available: {', '.join(sorted(drivers))})")
    target = drivers[driver]
    module_name, _, class_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise DriverUnavailableError(kind, f"driver {driver!r} cannot be imported from {module_name!r}: {exc}") from exc
    try:
        cls = getattr(module, class_name)
    except AttributeError:
        raise DriverUnavailableError(kind, f"driver {driver!r}: {module_name!r} has no {class_name!r}") from None
    interface = DEVICE_KINDS[kind]
    if not (isinstance(cls, type) and issubclass(cls, interface)):
        raise DriverUnavailableError(kind, f"driver {driver!r} ({target}) does not implement {interface.__name__}")
    return typing.cast(type[Device], cls)
