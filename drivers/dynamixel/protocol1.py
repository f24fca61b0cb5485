"""Dynamixel Protocol 1.0 packets (AX-12/AX-18/MX in 1.0 mode): checksum, encoding, parser.

Wire format (ROBOTIS e-manual, "Protocol 1.0")::

    FF FF | ID | LEN | INST | PARAM ... | CHK        CHK = ~(ID + LEN + INST + PARAMs) & 0xFF

``LEN`` counts the instruction (or error) byte, the parameters and the checksum. Status packets
put the error byte where the instruction goes; in 1.0 the error byte is a bit field (below).
There is no byte stuffing and no SYNC_READ; the header can appear in data, so the parser
resynchronises by checking the checksum and dropping one byte at a time on a mismatch.
"""

from __future__ import annotations

from drivers.dynamixel.protocol2 import Packet, PacketError

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
MAX_ID = 0xFD


class ErrorBit:
    INPUT_VOLTAGE = 0x01
    ANGLE_LIMIT = 0x02
    OVERHEATING = 0x04
    RANGE = 0x08
    CHECKSUM = 0x10
    OVERLOAD = 0x20
    INSTRUCTION = 0x40


ERROR_BIT_TEXT: dict[int, str] = {
    ErrorBit.INPUT_VOLTAGE: "input voltage out of range",
    ErrorBit.ANGLE_LIMIT: "goal position outside the angle limits",
    ErrorBit.OVERHEATING: "overheating",
    ErrorBit.RANGE: "command out of range",
    ErrorBit.CHECKSUM: "the servo saw a checksum mismatch",
    ErrorBit.OVERLOAD: "overload",
    ErrorBit.INSTRUCTION: "undefined instruction",
}

HARDWARE_BITS = ErrorBit.INPUT_VOLTAGE | ErrorBit.OVERHEATING | ErrorBit.OVERLOAD
"""Bits that report a hardware condition rather than a bad instruction."""


def checksum(data: bytes | bytearray) -> int:
    """~(sum of ID, LEN, INST/ERR and params) & 0xFF."""
    return (~sum(data)) & 0xFF


def encode(dxl_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction packet (or, with the error byte as ``instruction``, a status packet)."""
    if not (0 <= dxl_id <= MAX_ID or dxl_id == BROADCAST_ID):
        raise PacketError(f"id must be 0-{MAX_ID} or {BROADCAST_ID}, got {dxl_id}")
    length = len(params) + 2
    if length > 0xFF:
        raise PacketError(f"packet too long for Protocol 1.0 ({length})")
    body = bytes((dxl_id, length, instruction)) + bytes(params)
    return HEADER + body + bytes((checksum(body),))


class PacketParser:
    """Byte stream -> packets, resynchronising on bad checksums, impossible lengths and garbage.

    Packets come out as :class:`~drivers.dynamixel.protocol2.Packet` with the byte after LEN as
    ``instruction`` (for a status packet that is its error byte).
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.discarded = 0
        self.crc_errors = 0

    @property
    def pending(self) -> int:
        return len(self._buf)

    def reset(self) -> None:
        self.discarded += len(self._buf)
        self._buf.clear()

    def feed(self, data: bytes | bytearray) -> list[Packet]:
        buf = self._buf
        buf += data
        out: list[Packet] = []
        while True:
            start = buf.find(HEADER)
            if start < 0:
                keep = 1 if buf.endswith(b"\xff") else 0
                drop = len(buf) - keep
                if drop:
                    self.discarded += drop
                    del buf[:drop]
                return out
            if start:
                self.discarded += start
                del buf[:start]
            if len(buf) < 4:
                return out
            if buf[2] == 0xFF:  # "FF FF FF": the first FF is noise before a header
                self.discarded += 1
                del buf[:1]
                continue
            length = buf[3]
            if length < 2:
                self.discarded += 1
                del buf[:1]
                continue
            total = 4 + length
            if len(buf) < total:
                return out
            if checksum(buf[2 : total - 1]) != buf[total - 1]:
                self.crc_errors += 1
                self.discarded += 1
                del buf[:1]
                continue
            out.append(Packet(buf[2], buf[4], bytes(buf[5 : total - 1])))
            del buf[:total]


def error_text(error: int) -> str:
    """The set error bits, described (empty when none is set)."""
    return ", ".join(text for bit, text in ERROR_BIT_TEXT.items() if error & bit)
