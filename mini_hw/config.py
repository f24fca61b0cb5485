"""The robot's TOML configuration.

One table per device names its ``driver`` and gives that driver's parameters; a missing table means
the fake. Other top-level tables (``[dms]``, ``[perception]``...) belong to the layers above the
HAL, which read them with :meth:`RobotConfig.section`. Every mistake is reported as one
:class:`~mini_hw.errors.ConfigError` that names the file, the table and the key.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from mini_hw.devices import DEVICE_KINDS
from mini_hw.errors import ConfigError, DriverUnavailableError
from mini_hw.params import ParamError, build_params
from mini_hw.registry import load_driver

T = TypeVar("T")

DEFAULT_DRIVER = "fake"

SECTIONS: set[str] = {"robot", "dms", "perception", "sim"}
"""Top-level tables that are not devices; the layers that own them validate their content."""


@dataclass(frozen=True)
class DeviceConfig:
    """The driver chosen for one device slot and its validated parameters."""

    kind: str
    driver: str
    driver_class: type
    params: Any


@dataclass(frozen=True)
class RobotConfig:
    """A validated configuration: the devices, and the raw non-device sections."""

    devices: dict[str, DeviceConfig]
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str = "<defaults>"

    def section(self, name: str, cls: type[T]) -> T:
        """Build the dataclass ``cls`` from table ``[name]`` (defaults when the table is absent)."""
        table = self.sections.get(name, {})
        try:
            return build_params(cls, table)
        except ParamError as exc:
            raise ConfigError(exc.message, file=self.source, device=name, key=exc.key) from None


def load_config(path: str | Path | None = None) -> RobotConfig:
    """Read and validate a config file; ``None`` gives the all-fake robot."""
    if path is None:
        return parse_config({}, source="<defaults>")
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("file not found", file=source) from None
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror or exc}", file=source) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML: {exc}", file=source) from None
    return parse_config(data, source=source)


def parse_config(data: Mapping[str, Any], *, source: str = "<inline>") -> RobotConfig:
    """Validate an already-parsed TOML document."""
    for key in data:
        if key not in DEVICE_KINDS and key not in SECTIONS:
            known = ", ".join([*DEVICE_KINDS, *sorted(SECTIONS)])
            raise ConfigError(f"unknown table (known: {known})", file=source, key=key)
    devices: dict[str, DeviceConfig] = {}
    for kind in DEVICE_KINDS:
        table = data.get(kind, {})
        if not isinstance(table, Mapping):
            raise ConfigError(f"must be a table, got {type(table).__name__}", file=source, key=kind)
        devices[kind] = _device_config(kind, table, source)
    sections = {}
    for name in SECTIONS:
        if name in data:
            if not isinstance(data[name], Mapping):
                raise ConfigError(f"must be a table, got {type(data[name]).__name__}", file=source, key=name)
            sections[name] = dict(data[name])
    return RobotConfig(devices, sections, source)


def _device_config(kind: str, table: Mapping[str, Any], source: str) -> DeviceConfig:
    params_table = dict(table)
    driver = params_table.pop("driver", DEFAULT_DRIVER)
    if not isinstance(driver, str):
        raise ConfigError(f"must be a string, got {driver!r}", file=source, device=kind, key="driver")
    try:
        cls = load_driver(kind, driver)
    except DriverUnavailableError as exc:
        raise ConfigError(exc.message, file=source, device=kind, key="driver") from exc
    try:
        params = build_params(cls.Params, params_table)
    except ParamError as exc:
        raise ConfigError(f"{exc.message} (driver {driver!r})", file=source, device=kind, key=exc.key) from None
    return DeviceConfig(kind, driver, cls, params)
