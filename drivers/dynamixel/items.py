"""Direct access to the servos' control tables, for researchers and tools (``mini servo``)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

from drivers.dynamixel.control_table import ControlTable, Item
from mini_hw.errors import InvalidCommandError

if TYPE_CHECKING:
    from drivers.dynamixel.bus import DynamixelBus


class ControlTableAccess:
    """Read and write any control-table item of a joint's servo by name, and scan the bus.

    Mixed into :class:`~drivers.dynamixel.servos.DynamixelServos`, which provides the bus, the
    joints' ids and ``_call`` (the fault bookkeeping around every bus operation).
    """

    name: str
    table: ControlTable
    _ids: dict[str, int]
    if TYPE_CHECKING:
        @property
        def bus(self) -> DynamixelBus: ...

        def _call(self, fn: Callable[..., Any], *args: Any) -> Any: ...

        def _require_open(self) -> None: ...

    def scan(self, ids: Iterable[int] | None = None) -> dict[int, int]:
        """Servo ids that answer on the bus -> model number."""
        self._require_open()
        result: dict[int, int] = self._call(self.bus.scan, ids)
        return result

    def read_item(self, joint: str, item: str) -> int:
        """Read one control-table item (by name, e.g. ``"present_temperature"``) of a joint's servo."""
        self._require_open()
        entry = self._item(joint, item)
        data = self._call(self.bus.read, self._ids[joint], entry.address, entry.size)
        return entry.decode(data)

    def write_item(self, joint: str, item: str, value: int) -> None:
        """Write one control-table item of a joint's servo (the servo checks the value and access)."""
        self._require_open()
        entry = self._item(joint, item)
        if not entry.writable:
            raise InvalidCommandError(self.name, f"control-table item {item!r} is read-only")
        if item in ("goal_position", "id"):
            raise InvalidCommandError(self.name, f"use move() (not write_item) to set {item!r}")
        try:
            data = entry.encode(value)
        except OverflowError:
            raise InvalidCommandError(self.name, f"{value} does not fit {item!r} ({entry.size} bytes)") from None
        self._call(self.bus.write, self._ids[joint], entry.address, data)

    def _item(self, joint: str, item: str) -> Item:
        if joint not in self._ids:
            raise InvalidCommandError(self.name, f"unknown joint {joint!r}")
        try:
            return self.table.item(item)
        except KeyError as exc:
            raise InvalidCommandError(self.name, str(exc.args[0])) from None
