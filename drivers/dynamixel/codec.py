"""The two Dynamixel packet formats behind one interface, so the bus and the emulator are shared.

A :class:`Codec` knows how to frame instructions and status packets, how parameters of the
common instructions are laid out (1-byte addresses in 1.0, 2-byte in 2.0), how to parse a stream
and how to interpret a status packet's error byte.
"""

from __future__ import annotations

import abc
from collections.abc import Iterable, Mapping
from typing import Protocol

from drivers.dynamixel import protocol1 as p1
from drivers.dynamixel import protocol2 as p2
from drivers.dynamixel.protocol2 import Instruction, Packet, PacketError, Status


class Parser(Protocol):
    discarded: int
    crc_errors: int

    @property
    def pending(self) -> int: ...

    def feed(self, data: bytes | bytearray) -> list[Packet]: ...

    def reset(self) -> None: ...


class Codec(abc.ABC):
    """One protocol version's packet format."""

    version: int
    broadcast_id: int
    max_id: int
    supports_sync_read: bool
    status_overhead: int
    """Bytes of a status packet around its data (without stuffing)."""
    status_id_offset: int
    """Where the id is in an encoded packet (after the header)."""
    ping_data_size: int
    """Bytes of data in a PING's status packet (2.0: model number and firmware; 1.0: none)."""
    broadcast_ping: bool
    """Whether every servo answers a broadcast PING (2.0), so one packet scans the bus."""
    supports_reboot: bool
    """Whether the REBOOT instruction exists (2.0)."""
    eeprom_locked_by_torque: bool
    """Whether a servo refuses EEPROM writes while its torque is on (2.0 servos do)."""

    @abc.abstractmethod
    def encode_instruction(self, dxl_id: int, instruction: int, params: bytes = b"") -> bytes: ...

    @abc.abstractmethod
    def encode_status(self, dxl_id: int, error: int, data: bytes = b"") -> bytes: ...

    @abc.abstractmethod
    def parser(self) -> Parser: ...

    @abc.abstractmethod
    def status(self, packet: Packet) -> Status:
        """A received packet as a status packet (raise :class:`PacketError` if it is not one)."""

    @abc.abstractmethod
    def address(self, address: int) -> bytes: ...

    @abc.abstractmethod
    def parse_address(self, params: bytes) -> tuple[int, bytes]:
        """Split an address off the front of instruction parameters."""

    # -- interpretation of a status packet's error byte ----------------------------------------
    @abc.abstractmethod
    def command_error(self, error: int) -> str:
        """Why the instruction failed (empty when it did not): these errors are raised."""

    @abc.abstractmethod
    def hardware_alert(self, error: int) -> bool:
        """Whether the error byte flags a hardware condition (reported, not raised)."""

    @abc.abstractmethod
    def error_byte(self, kind: str) -> int:
        """The error byte a servo sends for ``kind`` (instruction, crc, range, length, limit, access)."""

    @abc.abstractmethod
    def alert_byte(self, hardware_bits: int) -> int:
        """The error byte of a servo with a hardware error (bits as in its hardware error status)."""

    def retryable(self, error: int) -> bool:
        """A status error worth one more attempt (the servo saw line noise)."""
        return False

    def alert_text(self, error: int) -> str | None:
        """The hardware alert the error byte describes by itself, or None when the servo must be
        asked (2.0 only flags it; the reason is in its Hardware Error Status item)."""
        return None

    def model_from_ping(self, data: bytes) -> int | None:
        """The model number carried by a PING's status data, or None when it must be read."""
        if len(data) < 2:
            return None
        return data[0] | (data[1] << 8)

    def identify_scan_ids(self, configured: Iterable[int]) -> Iterable[int] | None:
        """Which ids to scan when configured servos are missing (None: the whole bus at once)."""
        return None if self.broadcast_ping else range(min(self.max_id, max(configured, default=0) + 8) + 1)

    # -- parameter layouts ----------------------------------------------------------------------
    def read_params(self, address: int, size: int) -> bytes:
        return self.address(address) + self.address(size)

    def write_params(self, address: int, data: bytes) -> bytes:
        return self.address(address) + data

    def sync_write_params(self, address: int, size: int, items: Mapping[int, bytes]) -> bytes:
        out = bytearray(self.address(address) + self.address(size))
        for dxl_id, data in items.items():
            if len(data) != size:
                raise PacketError(f"sync write data for id {dxl_id} must be {size} bytes, got {len(data)}")
            out.append(dxl_id)
            out += data
        return bytes(out)

    def sync_read_params(self, address: int, size: int, ids: Iterable[int]) -> bytes:
        return self.address(address) + self.address(size) + bytes(ids)

    def status_size(self, data_size: int) -> int:
        return self.status_overhead + data_size


class Protocol2(Codec):
    version = 2
    broadcast_id = p2.BROADCAST_ID
    max_id = p2.MAX_ID
    supports_sync_read = True
    status_overhead = p2.STATUS_MIN_SIZE
    status_id_offset = 4
    ping_data_size = 3
    broadcast_ping = True
    supports_reboot = True
    eeprom_locked_by_torque = True

    def encode_instruction(self, dxl_id: int, instruction: int, params: bytes = b"") -> bytes:
        return p2.encode_instruction(dxl_id, instruction, params)

    def encode_status(self, dxl_id: int, error: int, data: bytes = b"") -> bytes:
        return p2.encode_status(dxl_id, error, data)

    def parser(self) -> Parser:
        return p2.PacketParser()

    def status(self, packet: Packet) -> Status:
        params = packet[2]
        if packet[1] != Instruction.STATUS or not params:
            return p2.as_status(packet)  # raises the precise PacketError
        return Status(packet[0], params[0], params[1:])

    def address(self, address: int) -> bytes:
        return bytes((address & 0xFF, (address >> 8) & 0xFF))

    def parse_address(self, params: bytes) -> tuple[int, bytes]:
        if len(params) < 2:
            raise PacketError("parameters too short for an address")
        return params[0] | (params[1] << 8), params[2:]

    def command_error(self, error: int) -> str:
        code = error & 0x7F
        if not code:
            return ""
        return p2.STATUS_ERROR_TEXT.get(code, f"unknown error number {code}")

    def hardware_alert(self, error: int) -> bool:
        return bool(error & p2.ALERT_BIT)

    def error_byte(self, kind: str) -> int:
        return {
            "fail": p2.StatusError.RESULT_FAIL,
            "instruction": p2.StatusError.INSTRUCTION,
            "crc": p2.StatusError.CRC,
            "range": p2.StatusError.DATA_RANGE,
            "length": p2.StatusError.DATA_LENGTH,
            "limit": p2.StatusError.DATA_LIMIT,
            "access": p2.StatusError.ACCESS,
        }[kind]

    def alert_byte(self, hardware_bits: int) -> int:
        return p2.ALERT_BIT if hardware_bits else 0

    def retryable(self, error: int) -> bool:
        return (error & 0x7F) == p2.StatusError.CRC


class Protocol1(Codec):
    version = 1
    broadcast_id = p1.BROADCAST_ID
    max_id = p1.MAX_ID
    supports_sync_read = False
    status_overhead = 6
    status_id_offset = 2
    ping_data_size = 0
    broadcast_ping = False
    supports_reboot = False
    eeprom_locked_by_torque = False

    def encode_instruction(self, dxl_id: int, instruction: int, params: bytes = b"") -> bytes:
        return p1.encode(dxl_id, instruction, params)

    def encode_status(self, dxl_id: int, error: int, data: bytes = b"") -> bytes:
        return p1.encode(dxl_id, error, data)

    def parser(self) -> Parser:
        return p1.PacketParser()

    def status(self, packet: Packet) -> Status:
        return Status(packet.id, packet.instruction, packet.params)

    def address(self, address: int) -> bytes:
        if not 0 <= address <= 0xFF:
            raise PacketError(f"Protocol 1.0 addresses and sizes are one byte, got {address}")
        return bytes((address,))

    def parse_address(self, params: bytes) -> tuple[int, bytes]:
        if not params:
            raise PacketError("parameters too short for an address")
        return params[0], params[1:]

    def command_error(self, error: int) -> str:
        return p1.error_text(error & ~p1.HARDWARE_BITS & 0x7F)

    def hardware_alert(self, error: int) -> bool:
        return bool(error & p1.HARDWARE_BITS)

    def error_byte(self, kind: str) -> int:
        return {
            "fail": p1.ErrorBit.INSTRUCTION,
            "instruction": p1.ErrorBit.INSTRUCTION,
            "crc": p1.ErrorBit.CHECKSUM,
            "range": p1.ErrorBit.RANGE,
            "length": p1.ErrorBit.RANGE,
            "limit": p1.ErrorBit.ANGLE_LIMIT,
            "access": p1.ErrorBit.RANGE,
        }[kind]

    def alert_byte(self, hardware_bits: int) -> int:
        return hardware_bits & p1.HARDWARE_BITS

    def retryable(self, error: int) -> bool:
        return bool(error & p1.ErrorBit.CHECKSUM)

    def alert_text(self, error: int) -> str | None:
        return f"hardware alert: {p1.error_text(error)}"


CODECS: dict[int, Codec] = {1: Protocol1(), 2: Protocol2()}

__all__ = ["CODECS", "Codec", "Instruction", "Packet", "PacketError", "Parser", "Protocol1", "Protocol2", "Status"]
