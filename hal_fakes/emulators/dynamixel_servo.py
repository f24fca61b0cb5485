"""One emulated Dynamixel servo: its control-table memory, true position and alerts."""

from __future__ import annotations

from dataclasses import dataclass, field

from drivers.dynamixel.control_table import ControlTable


@dataclass
class EmulatedServo:
    """One servo's state: its control-table memory and its true (fractional) position."""

    table: ControlTable
    memory: bytearray
    position: float
    """True position in ticks (present_position is this, rounded)."""
    silent: bool = False
    """When True the servo ignores everything (it stopped answering)."""
    registered: list[tuple[int, bytes]] = field(default_factory=list)

    def get(self, name: str) -> int:
        item = self.table.item(name)
        return item.decode(self.memory[item.address : item.address + item.size])

    def put(self, name: str, value: int) -> None:
        item = self.table.item(name)
        self.memory[item.address : item.address + item.size] = item.encode(value)

    @property
    def id(self) -> int:
        return self.get("id")

    @property
    def torque(self) -> bool:
        return bool(self.get("torque_enable"))

    @property
    def hardware_error(self) -> int:
        name = self.table.hardware_error_item
        return self.get(name) if name else self._hw_bits

    _hw_bits: int = 0

    def position_limits(self) -> tuple[int, int]:
        """The goal positions this servo accepts, in ticks (its limit items, else the table's range)."""
        if "min_position_limit" in self.table.items:
            return self.get("min_position_limit"), self.get("max_position_limit")
        if "cw_angle_limit" in self.table.items:
            return self.get("cw_angle_limit"), self.get("ccw_angle_limit")
        return self.table.min_tick, self.table.max_tick
