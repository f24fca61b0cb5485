"""Shared resources: one bus or board that several devices use, declared once in the config.

Mini's touch pads and LEDs are two HAL devices but one body board on one CAN bus. Rather than let
the drivers find each other through module-level state, the config declares the board once as a
resource and each device names it (as Viam components name their dependencies, and as
ros2_control has one ``SystemInterface`` per board)::

    [resources.body]
    type = "bodyboard"          # an entry point of the group "mini_hw.resources"
    channel = "can0"            # the resource type's own parameters

    [touch]
    driver = "bodyboard"
    resource = "body"

The robot builds each resource once, opens it before the devices that name it, hands it to their
constructors (``resource=``) and closes it after them. A driver says which resource type it
needs with its ``Resource`` class attribute; the config checks the match when it loads.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, Any, ClassVar, cast

from mini_hw.clock import Clock, MonotonicClock
from mini_hw.device import Device, NoParams, OpenOnEnter
from mini_hw.errors import DriverUnavailableError
from mini_hw.registry import import_entry_point

if TYPE_CHECKING:
    from mini_hw.config import DeviceConfig, RobotConfig

ENTRY_POINT_GROUP = "mini_hw.resources"


class Resource(OpenOnEnter, abc.ABC):
    """Something several devices share. Construction never touches hardware; :meth:`open` does.

    Subclasses set ``Params`` (a frozen dataclass, built from the ``[resources.<name>]`` table).
    ``open`` and ``close`` are idempotent; ``close`` must not raise for a broken transport.
    """

    Params: ClassVar[type[Any]] = NoParams
    type_name: ClassVar[str] = "resource"
    """The resource type's entry-point name (what ``type = ...`` says), for messages."""

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        self.params = params if params is not None else self.Params()
        self.clock: Clock = clock if clock is not None else MonotonicClock()
        self.name = name or type(self).__name__

    @property
    @abc.abstractmethod
    def is_open(self) -> bool: ...

    @abc.abstractmethod
    def open(self) -> None:
        """Connect; raise :class:`~mini_hw.errors.DeviceInitError` (named after the resource) on failure."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release the connection."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} {'open' if self.is_open else 'closed'}>"


def load_resource_type(type_name: str) -> type[Resource]:
    """The class registered as resource type ``type_name`` (entry point group ``mini_hw.resources``)."""
    cls = import_entry_point(ENTRY_POINT_GROUP, type_name, what="resource type")
    if not (isinstance(cls, type) and issubclass(cls, Resource)):
        raise DriverUnavailableError("resources", f"resource type {type_name!r} ({cls!r}) is not a Resource")
    return cls


def build_resources(config: RobotConfig, clock: Clock) -> dict[str, Resource]:
    """One object per resource that some device of ``config`` names (unused ones are not built,
    so a robot whose body-board devices are switched to fakes does not need the board)."""
    used = {dev.resource for dev in config.devices.values() if dev.resource is not None}
    return {
        name: cast(Resource, res.resource_class(res.params, clock=clock, name=name))
        for name, res in config.resources.items()
        if name in used
    }


def build_device(dev_cfg: DeviceConfig, clock: Clock, resources: dict[str, Resource]) -> Device:
    """The device of one config table, handed its resource when it names one."""
    extra: dict[str, Any] = {} if dev_cfg.resource is None else {"resource": resources[dev_cfg.resource]}
    return cast(Device, dev_cfg.driver_class(dev_cfg.params, clock=clock, name=dev_cfg.kind, **extra))
