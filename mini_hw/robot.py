"""The robot: every device of Mini, opened and closed together."""

from __future__ import annotations

import contextlib
from pathlib import Path
from types import TracebackType
from typing import Any

from mini_hw.clock import Clock, MonotonicClock
from mini_hw.config import RobotConfig, load_config
from mini_hw.device import Device, DeviceHealth
from mini_hw.devices import DEVICE_KINDS, Camera, Eyes, Leds, Servos, Speaker, Tablet, TouchSensors, VoiceActivity
from mini_hw.errors import HalError
from mini_hw.events import FaultEvent
from mini_hw.resources import Resource, build_device, build_resources


class Robot:
    """Mini's devices behind their interfaces.

    Build it from a config with :meth:`from_config` (no config: every device is a fake), or from
    device objects directly. ``open()`` opens the shared resources (:mod:`mini_hw.resources`), then
    every device, and if one fails closes those already open before re-raising; ``close()`` first
    sends the servos to their rest pose and turns their torque off, then closes every device and
    after them the resources; it is idempotent and never stops half-way.
    """

    camera: Camera
    touch: TouchSensors
    voice: VoiceActivity
    leds: Leds
    eyes: Eyes
    servos: Servos
    tablet: Tablet
    speaker: Speaker

    def __init__(
        self,
        devices: dict[str, Device],
        *,
        clock: Clock,
        config: RobotConfig | None = None,
        resources: dict[str, Resource] | None = None,
    ):
        missing = [k for k in DEVICE_KINDS if k not in devices]
        if missing:
            raise ValueError(f"a robot needs every device; missing: {', '.join(missing)}")
        for kind, device in devices.items():
            if kind not in DEVICE_KINDS:
                raise ValueError(f"unknown device slot {kind!r}")
            if not isinstance(device, DEVICE_KINDS[kind]):
                raise TypeError(f"{kind}: {type(device).__name__} does not implement {DEVICE_KINDS[kind].__name__}")
            setattr(self, kind, device)
        self.speaker.attach_mouth(self.leds)  # the mouth LEDs follow the loudness of speech
        self.devices: dict[str, Device] = dict(devices)
        self.resources: dict[str, Resource] = dict(resources or {})
        self.clock = clock
        self.config = config
        self._open = False
        self.rest_timeout_s = 5.0

    @classmethod
    def from_config(cls, config: str | Path | RobotConfig | None = None, *, clock: Clock | None = None) -> Robot:
        """Create (not open) the devices the config names, all sharing one clock."""
        cfg = config if isinstance(config, RobotConfig) else load_config(config)
        clock = clock if clock is not None else MonotonicClock()
        resources = build_resources(cfg, clock)
        devices = {kind: build_device(dev_cfg, clock, resources) for kind, dev_cfg in cfg.devices.items()}
        return cls(devices, clock=clock, config=cfg, resources=resources)

    @property
    def is_open(self) -> bool:
        return self._open

    def open(self) -> None:
        """Open every device; on failure close the ones already opened and re-raise."""
        if self._open:
            return
        opened: list[Device | Resource] = []
        parts: list[Device | Resource] = [*self.resources.values(), *self.devices.values()]
        try:
            for part in parts:
                part.open()
                opened.append(part)
        except BaseException:
            for part in reversed(opened):
                with contextlib.suppress(HalError):
                    part.close()
            raise
        self._open = True

    def close(self) -> None:
        """Rest pose, torque off, close everything. Errors are collected and the first re-raised
        after every device had its chance to close."""
        if not self._open:
            return
        errors: list[BaseException] = []
        try:
            self._rest_servos()
        except HalError as exc:
            errors.append(exc)
        parts: list[Device | Resource] = [*self.devices.values(), *self.resources.values()]
        for part in parts:
            try:
                part.close()
            except HalError as exc:
                errors.append(exc)
        self._open = False
        if errors:
            raise errors[0]

    def _rest_servos(self) -> None:
        servos = self.servos
        if not servos.is_open:
            return
        try:
            servos.move(servos.rest_pose())
            servos.wait_until_still(self.rest_timeout_s)
        finally:
            servos.set_torque(False)

    def health(self) -> dict[str, DeviceHealth]:
        """Each device's health, without raising."""
        report: dict[str, DeviceHealth] = {}
        for kind, device in self.devices.items():
            try:
                report[kind] = device.health()
            except HalError as exc:
                report[kind] = DeviceHealth(False, str(exc))
        return report

    def poll_faults(self) -> list[FaultEvent]:
        """Fault events of every device since the last poll, in time order."""
        events: list[FaultEvent] = []
        for device in self.devices.values():
            events.extend(device.poll_faults())
        return sorted(events, key=lambda e: e.timestamp)

    def __enter__(self) -> Robot:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        drivers: dict[str, Any] = {k: type(d).__name__ for k, d in self.devices.items()}
        return f"<Robot {'open' if self._open else 'closed'} {drivers}>"
