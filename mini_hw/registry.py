"""Which class implements which driver name.

Every driver, this project's own included, is an entry point of the group ``mini_hw.drivers``
named ``"<device>.<driver>"`` whose value is ``"module:Class"`` (every kind also has the built-in
``"absent"``, :mod:`mini_hw.absent`); shared resources likewise are entry points of the group
``mini_hw.resources`` named by their type; it is imported only when a config
asks for it, so a robot without a CAN adapter never imports python-can, and the HAL names no module
of the layers above it (the built-in ones are declared in this project's ``pyproject.toml``)::

    [project.entry-points."mini_hw.drivers"]
    "servos.herkulex" = "my_pkg.herkulex:HerkulexServos"
"""

from __future__ import annotations

import importlib
import typing
from importlib import metadata

from mini_hw.absent import ABSENT_DRIVER, absent_class
from mini_hw.device import Device
from mini_hw.devices import DEVICE_KINDS
from mini_hw.errors import DriverUnavailableError
from mini_hw.resources import Resource

ENTRY_POINT_GROUP = "mini_hw.drivers"
RESOURCE_GROUP = "mini_hw.resources"

_groups: dict[str, tuple[metadata.EntryPoint, ...]] = {}


def installed_entry_points(group: str) -> tuple[metadata.EntryPoint, ...]:
    """The installed entry points of ``group``, read once per process: ``importlib.metadata``
    scans every installed distribution's metadata at each call (about 9 ms in a venv of 110
    packages), and loading one config asked for them some thirty times. :func:`forget_entry_points`
    makes the next call read them again (a program that installs a package while it runs)."""
    found = _groups.get(group)
    if found is None:
        found = _groups[group] = tuple(metadata.entry_points(group=group))
    return found


def forget_entry_points() -> None:
    """Read the installed entry points again at the next :func:`installed_entry_points`."""
    _groups.clear()


def load_plugin_modules(group: str, *, what: str, error: type[Exception]) -> None:
    """Import the module each entry point of ``group`` names, in name order, so that the
    registrations it makes at import run (the DMS's behaviours and learners). A plugin that fails
    to import is one ``error`` naming it and its module, not a traceback of someone else's code."""
    for ep in sorted(installed_entry_points(group), key=lambda e: e.name):
        try:
            ep.load()
        except Exception as exc:  # a plugin's own bug: one line naming it
            raise error(f"{what} plugin {ep.name!r} ({ep.value}) failed to load: {exc}") from exc


def all_drivers() -> dict[str, dict[str, str]]:
    """Device kind -> driver name -> ``module:Class``, for every kind (empty where none is installed).

    The first entry point of a name wins, so a second package cannot silently replace a driver.
    """
    found: dict[str, dict[str, str]] = {kind: {} for kind in DEVICE_KINDS}
    for ep in installed_entry_points(ENTRY_POINT_GROUP):
        device, _, driver = ep.name.partition(".")
        if device in found and driver:
            found[device].setdefault(driver, ep.value)
    return found


def available_drivers(kind: str) -> dict[str, str]:
    """Every driver name installed for ``kind``."""
    if kind not in DEVICE_KINDS:
        raise DriverUnavailableError(kind, f"no such device kind (known: {', '.join(DEVICE_KINDS)})")
    return all_drivers()[kind]


def load_driver(kind: str, driver: str) -> type[Device]:
    """Import and return the class of ``driver`` for device ``kind``.

    Raises :class:`DriverUnavailableError` for an unknown name, a module that fails to import
    (with the import error as cause, never swallowed), or a class of the wrong interface.
    """
    drivers = available_drivers(kind)
    if driver == ABSENT_DRIVER:
        return absent_class(kind)
    if driver not in drivers:
        known = ", ".join([*sorted(drivers), ABSENT_DRIVER])
        raise DriverUnavailableError(kind, f"unknown driver {driver!r} (available: {known})")
    cls = _import_target(drivers[driver], kind, f"driver {driver!r}")
    target = drivers[driver]
    interface = DEVICE_KINDS[kind]
    if not (isinstance(cls, type) and issubclass(cls, interface)):
        raise DriverUnavailableError(kind, f"driver {driver!r} ({target}) does not implement {interface.__name__}")
    return typing.cast(type[Device], cls)


def load_resource_type(type_name: str) -> type[Resource]:
    """The class registered as resource type ``type_name`` (entry point group ``mini_hw.resources``)."""
    cls = import_entry_point(RESOURCE_GROUP, type_name, what="resource type")
    if not (isinstance(cls, type) and issubclass(cls, Resource)):
        raise DriverUnavailableError("resources", f"resource type {type_name!r} ({cls!r}) is not a Resource")
    return cls


def import_entry_point(group: str, name: str, *, what: str) -> object:
    """Import the object that entry point ``name`` of ``group`` names (the first one wins).

    Raises :class:`DriverUnavailableError` for an unknown name or an import that fails.
    """
    targets: dict[str, str] = {}
    for ep in installed_entry_points(group):
        targets.setdefault(ep.name, ep.value)
    if name not in targets:
        raise DriverUnavailableError(group, f"unknown {what} {name!r} (available: {', '.join(sorted(targets))})")
    return _import_target(targets[name], group, f"{what} {name!r}")


def _import_target(target: str, where: str, label: str) -> object:
    """``module:attribute`` imported, with errors that name ``label``."""
    module_name, _, attribute = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise DriverUnavailableError(where, f"{label} cannot be imported from {module_name!r}: {exc}") from exc
    try:
        return getattr(module, attribute)
    except AttributeError:
        raise DriverUnavailableError(where, f"{label}: {module_name!r} has no {attribute!r}") from None
