"""The robot's TOML configuration.

One table per device names its ``driver`` and gives that driver's parameters; a missing table means
the fake. Other top-level tables (``[dms]``, ``[perception]``...) belong to the layers above the
HAL, which read them with :meth:`RobotConfig.section`. ``[resources.<name>]`` tables declare what
several devices share (a bus, a board: :mod:`mini_hw.resources`); a device table names one with
``resource = "<name>"``. Every mistake is reported as one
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

MAX_CONFIG_BYTES = 1 << 20
"""A config file is a few kilobytes; anything over a megabyte is refused before it is parsed."""

SECTIONS: set[str] = {"robot", "dms", "perception", "sim"}
"""Top-level tables that are not devices; the layers that own them validate their content."""

RESOURCES = "resources"
"""The table of shared resources (``[resources.<name>]``, each with a ``type``)."""


@dataclass(frozen=True)
class DeviceConfig:
    """The driver chosen for one device slot and its validated parameters."""

    kind: str
    driver: str
    driver_class: type
    params: Any
    resource: str | None = None
    """The name of the ``[resources.<name>]`` table this device shares, if its driver needs one."""


@dataclass(frozen=True)
class ResourceConfig:
    """One shared resource: its type's class and validated parameters."""

    name: str
    type_name: str
    resource_class: type
    params: Any


@dataclass(frozen=True)
class RobotConfig:
    """A validated configuration: the devices, and the raw non-device sections."""

    devices: dict[str, DeviceConfig]
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str = "<defaults>"
    resources: dict[str, ResourceConfig] = field(default_factory=dict)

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
        with Path(path).open("rb") as f:
            raw = f.read(MAX_CONFIG_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError("file not found", file=source) from None
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror or exc}", file=source) from None
    except ValueError as exc:  # a path with a NUL character
        raise ConfigError(f"cannot read: {exc}", file=source) from None
    return parse_config_bytes(raw, source=source)


def parse_config_bytes(raw: bytes, *, source: str = "<inline>") -> RobotConfig:
    """Validate a config file's bytes (UTF-8 TOML, at most :data:`MAX_CONFIG_BYTES`)."""
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(f"too large (more than {MAX_CONFIG_BYTES} bytes): not a config file", file=source)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        why = f"not UTF-8 text: byte 0x{raw[exc.start]:02x} at line {line} ({exc.reason})"
        raise ConfigError(why, file=source) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML: {exc}", file=source) from None
    except RecursionError:
        raise ConfigError("malformed TOML: arrays or tables nested too deeply", file=source) from None
    return parse_config(data, source=source)


def parse_config(data: Mapping[str, Any], *, source: str = "<inline>") -> RobotConfig:
    """Validate an already-parsed TOML document."""
    for key in data:
        if key not in DEVICE_KINDS and key not in SECTIONS and key != RESOURCES:
            known = ", ".join([*DEVICE_KINDS, *sorted(SECTIONS), RESOURCES])
            raise ConfigError(f"unknown table (known: {known})", file=source, key=key)
    resources = _resource_configs(_table(data, RESOURCES, source), source)
    devices: dict[str, DeviceConfig] = {}
    for kind in DEVICE_KINDS:
        devices[kind] = _device_config(kind, _table(data, kind, source), source, resources)
    sections = {name: dict(_table(data, name, source)) for name in SECTIONS if name in data}
    return RobotConfig(devices, sections, source, resources)


def _table(data: Mapping[str, Any], key: str, source: str, device: str | None = None) -> Mapping[str, Any]:
    table = data.get(key, {})
    if not isinstance(table, Mapping):
        raise ConfigError(f"must be a table, got {type(table).__name__}", file=source, device=device, key=key)
    return table


def _string(table: dict[str, Any], key: str, default: str | None, source: str, where: str) -> str | None:
    value = table.pop(key, default)
    if value is not None and not isinstance(value, str):
        raise ConfigError(f"must be a string, got {value!r}", file=source, device=where, key=key)
    return value


def _params(cls: type, table: dict[str, Any], source: str, where: str, what: str) -> Any:
    try:
        return build_params(cls, table)
    except ParamError as exc:
        raise ConfigError(f"{exc.message} ({what})", file=source, device=where, key=exc.key) from None


def _resource_configs(tables: Mapping[str, Any], source: str) -> dict[str, ResourceConfig]:
    from mini_hw.resources import load_resource_type  # (it imports this module's types)

    resources = {}
    for name in tables:
        where = f"{RESOURCES}.{name}"
        table = dict(_table(tables, name, source, RESOURCES))
        type_name = _string(table, "type", None, source, where)
        if type_name is None:
            raise ConfigError("missing key: every resource names its type", file=source, device=where, key="type")
        try:
            cls = load_resource_type(type_name)
        except DriverUnavailableError as exc:
            raise ConfigError(exc.message, file=source, device=where, key="type") from exc
        params = _params(cls.Params, table, source, where, f"resource type {type_name!r}")
        resources[name] = ResourceConfig(name, type_name, cls, params)
    return resources


def _device_config(
    kind: str, table: Mapping[str, Any], source: str, resources: Mapping[str, ResourceConfig]
) -> DeviceConfig:
    params_table = dict(table)
    driver = _string(params_table, "driver", DEFAULT_DRIVER, source, kind) or DEFAULT_DRIVER
    try:
        cls = load_driver(kind, driver)
    except DriverUnavailableError as exc:
        raise ConfigError(exc.message, file=source, device=kind, key="driver") from exc
    resource = _string(params_table, "resource", None, source, kind)
    _check_resource(cls, driver, resource, resources, source, kind)
    params = _params(cls.Params, params_table, source, kind, f"driver {driver!r}")
    return DeviceConfig(kind, driver, cls, params, resource)


def _check_resource(
    cls: type, driver: str, resource: str | None, resources: Mapping[str, ResourceConfig], source: str, kind: str
) -> None:
    """The device names a resource exactly when its driver needs one, and of the right type."""
    needed: type | None = getattr(cls, "Resource", None)
    if needed is None:
        if resource is not None:
            raise ConfigError(f"driver {driver!r} uses no shared resource", file=source, device=kind, key="resource")
        return
    if resource is None:
        of_type = [name for name, res in resources.items() if issubclass(res.resource_class, needed)]
        type_name = getattr(needed, "type_name", needed.__name__)
        name = of_type[0] if of_type else type_name
        declare = (
            ""
            if of_type
            else f"declare [{RESOURCES}.{name}] with type = {type_name!r} (the shared settings go there) and "
        )
        raise ConfigError(
            f"driver {driver!r} shares its {needed.__name__} with other devices: {declare}write "
            f"resource = {name!r} here (docs/config.md, 'Shared resources')",
            file=source,
            device=kind,
            key="resource",
        )
    if resource not in resources:
        known = ", ".join(sorted(resources)) or "none declared"
        raise ConfigError(
            f"no [{RESOURCES}.{resource}] table (known: {known})", file=source, device=kind, key="resource"
        )
    if not issubclass(resources[resource].resource_class, needed):
        raise ConfigError(
            f"[{RESOURCES}.{resource}] is a {resources[resource].type_name!r}, "
            f"driver {driver!r} needs a {needed.__name__}",
            file=source,
            device=kind,
            key="resource",
        )
