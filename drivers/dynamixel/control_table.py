"""Control tables as data: where each item lives, how big it is, and how to convert units.

A new servo model is a new :class:`ControlTable` (addresses from its e-manual page), not new code:
the driver and the emulator only use the item names listed in :data:`REQUIRED_ITEMS` plus the
unit conversions here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Item:
    """One control-table item: byte address, size (1, 2 or 4, little-endian), access."""

    address: int
    size: int
    writable: bool = True
    eeprom: bool = False
    """EEPROM items are locked while torque is on (X series)."""
    signed: bool = False
    default: int = 0
    """Factory value (used by the emulator)."""

    def encode(self, value: int) -> bytes:
        return int(value).to_bytes(self.size, "little", signed=self.signed)

    def decode(self, data: bytes | bytearray) -> int:
        return int.from_bytes(data[: self.size], "little", signed=self.signed)


REQUIRED_ITEMS = (
    "model_number",
    "firmware_version",
    "id",
    "torque_enable",
    "goal_position",
    "present_position",
    "moving",
)
"""Items every table must define; ``speed_item`` names the one that sets the travel speed."""


@dataclass(frozen=True)
class ControlTable:
    """What the driver and the emulator need to know about one servo family."""

    name: str
    protocol: int
    """1 or 2: the packet format these servos speak."""
    models: Mapping[int, str]
    """Model numbers (as PING / address 0 report them) -> model names; the first is the emulator's default."""
    items: Mapping[str, Item]
    size: int
    """Bytes of control-table memory."""
    ticks_per_degree: float
    center_tick: int
    """The raw position at the servo's mechanical centre (joint angle 0 with no offset)."""
    min_tick: int
    max_tick: int
    speed_item: str
    """The item that sets travel speed (``profile_velocity`` on X, ``moving_speed`` on AX)."""
    speed_unit_dps: float
    """Degrees per second per LSB of ``speed_item``."""
    speed_max: int
    speed_zero_is_max: bool = True
    """Whether a raw speed of 0 means "as fast as possible" (true on X and AX)."""
    hardware_error_item: str | None = None
    """Item with the hardware-error bits (Protocol 2.0 only; in 1.0 they are in the status byte)."""
    hardware_error_bits: Mapping[int, str] = field(default_factory=dict)
    max_speed_dps: float = 360.0
    """Speed at which the emulator moves for ``speed == 0`` (no-load speed)."""

    def __post_init__(self) -> None:
        missing = [name for name in (*REQUIRED_ITEMS, self.speed_item) if name not in self.items]
        if missing:
            raise ValueError(f"control table {self.name!r} lacks items {missing}")
        for name, item in self.items.items():
            if item.size not in (1, 2, 4) or item.address + item.size > self.size:
                raise ValueError(f"control table {self.name!r}: item {name!r} does not fit")

    def item(self, name: str) -> Item:
        try:
            return self.items[name]
        except KeyError:
            raise KeyError(f"control table {self.name!r} has no item {name!r}") from None

    def model_name(self, model_number: int) -> str | None:
        return self.models.get(model_number)

    def degrees_to_ticks(self, servo_deg: float) -> int:
        """Servo angle (0 = centre) to a raw position, not clamped."""
        return int(round(self.center_tick + servo_deg * self.ticks_per_degree))

    def ticks_to_degrees(self, ticks: int) -> float:
        return (ticks - self.center_tick) / self.ticks_per_degree

    def speed_to_raw(self, dps: float) -> int:
        """Speed in degrees/s to the raw speed value: at least 1 (0 would mean full speed)."""
        raw = int(round(abs(dps) / self.speed_unit_dps))
        return max(1, min(self.speed_max, raw))

    def raw_to_speed(self, raw: int) -> float:
        if raw == 0 and self.speed_zero_is_max:
            return self.max_speed_dps
        return raw * self.speed_unit_dps


def _x_items() -> dict[str, Item]:
    E = True  # EEPROM area (addresses 0-63)
    return {
        "model_number": Item(0, 2, writable=False, eeprom=E),
        "model_information": Item(2, 4, writable=False, eeprom=E),
        "firmware_version": Item(6, 1, writable=False, eeprom=E, default=46),
        "id": Item(7, 1, eeprom=E, default=1),
        "baud_rate": Item(8, 1, eeprom=E, default=1),
        "return_delay_time": Item(9, 1, eeprom=E, default=250),
        "drive_mode": Item(10, 1, eeprom=E),
        "operating_mode": Item(11, 1, eeprom=E, default=3),
        "secondary_id": Item(12, 1, eeprom=E, default=255),
        "protocol_type": Item(13, 1, eeprom=E, default=2),
        "homing_offset": Item(20, 4, eeprom=E, signed=True),
        "moving_threshold": Item(24, 4, eeprom=E, default=10),
        "temperature_limit": Item(31, 1, eeprom=E, default=72),
        "max_voltage_limit": Item(32, 2, eeprom=E, default=140),
        "min_voltage_limit": Item(34, 2, eeprom=E, default=60),
        "pwm_limit": Item(36, 2, eeprom=E, default=885),
        "velocity_limit": Item(44, 4, eeprom=E, default=265),
        "max_position_limit": Item(48, 4, eeprom=E, default=4095),
        "min_position_limit": Item(52, 4, eeprom=E, default=0),
        "shutdown": Item(63, 1, eeprom=E, default=52),
        "torque_enable": Item(64, 1),
        "led": Item(65, 1),
        "status_return_level": Item(68, 1, default=2),
        "registered_instruction": Item(69, 1, writable=False),
        "hardware_error_status": Item(70, 1, writable=False),
        "profile_acceleration": Item(108, 4),
        "profile_velocity": Item(112, 4),
        "goal_position": Item(116, 4, signed=True),
        "moving": Item(122, 1, writable=False),
        "moving_status": Item(123, 1, writable=False),
        "present_load": Item(126, 2, writable=False, signed=True),
        "present_velocity": Item(128, 4, writable=False, signed=True),
        "present_position": Item(132, 4, writable=False, signed=True),
        "present_input_voltage": Item(144, 2, writable=False, default=120),
        "present_temperature": Item(146, 1, writable=False, default=35),
    }


X_SERIES = ControlTable(
    name="x-series",
    protocol=2,
    models={
        1060: "XL430-W250",
        1070: "XC430-W150",
        1080: "XC430-W240",
        1020: "XM430-W350",
        1030: "XM430-W210",
        1000: "XH430-W210",
        1010: "XH430-W350",
        1120: "XM540-W270",
        1190: "XL330-M077",
        1200: "XL330-M288",
    },
    items=_x_items(),
    size=147,
    ticks_per_degree=4096 / 360.0,
    center_tick=2048,
    min_tick=0,
    max_tick=4095,
    speed_item="profile_velocity",
    speed_unit_dps=0.229 * 6.0,  # 0.229 rpm per LSB
    speed_max=32767,
    hardware_error_item="hardware_error_status",
    hardware_error_bits={
        0x01: "input voltage error",
        0x04: "overheating",
        0x08: "motor encoder error",
        0x10: "electrical shock",
        0x20: "overload",
    },
    max_speed_dps=265 * 0.229 * 6.0,
)
"""ROBOTIS X series (XL430, XC430, XM430, XH430, XM540, XL330) in Protocol 2.0, 4096 ticks per turn.

The items used by the driver sit at the same addresses on all of them; velocity limits and
unit details differ slightly (the XL330's velocity limit is higher): the table's
``max_speed_dps`` is the XL430's, used only by the emulator."""


AX_SERIES = ControlTable(
    name="ax-series",
    protocol=1,
    models={12: "AX-12A", 18: "AX-18A", 300: "AX-12W"},
    items={
        "model_number": Item(0, 2, writable=False, eeprom=True, default=12),
        "firmware_version": Item(2, 1, writable=False, eeprom=True, default=24),
        "id": Item(3, 1, eeprom=True, default=1),
        "baud_rate": Item(4, 1, eeprom=True, default=1),
        "return_delay_time": Item(5, 1, eeprom=True, default=250),
        "cw_angle_limit": Item(6, 2, eeprom=True, default=0),
        "ccw_angle_limit": Item(8, 2, eeprom=True, default=1023),
        "temperature_limit": Item(11, 1, eeprom=True, default=70),
        "min_voltage_limit": Item(12, 1, eeprom=True, default=60),
        "max_voltage_limit": Item(13, 1, eeprom=True, default=140),
        "max_torque": Item(14, 2, eeprom=True, default=1023),
        "status_return_level": Item(16, 1, eeprom=True, default=2),
        "alarm_led": Item(17, 1, eeprom=True, default=36),
        "shutdown": Item(18, 1, eeprom=True, default=36),
        "torque_enable": Item(24, 1),
        "led": Item(25, 1),
        "goal_position": Item(30, 2),
        "moving_speed": Item(32, 2),
        "torque_limit": Item(34, 2, default=1023),
        "present_position": Item(36, 2, writable=False),
        "present_speed": Item(38, 2, writable=False),
        "present_load": Item(40, 2, writable=False),
        "present_voltage": Item(42, 1, writable=False, default=120),
        "present_temperature": Item(43, 1, writable=False, default=35),
        "registered": Item(44, 1, writable=False),
        "moving": Item(46, 1, writable=False),
        "lock": Item(47, 1),
        "punch": Item(48, 2, default=32),
    },
    size=50,
    ticks_per_degree=1023 / 300.0,
    center_tick=512,
    min_tick=0,
    max_tick=1023,
    speed_item="moving_speed",
    speed_unit_dps=0.111 * 6.0,  # 0.111 rpm per LSB
    speed_max=1023,
    max_speed_dps=114 * 6.0,
)
"""ROBOTIS AX-12A/AX-18A in Protocol 1.0: 1024 ticks over 300 degrees."""


CONTROL_TABLES: dict[str, ControlTable] = {t.name: t for t in (X_SERIES, AX_SERIES)}
"""Tables by the name used in configs (``model = "x-series"``)."""
