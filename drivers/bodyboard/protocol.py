"""The body board's CAN messages: the DBC file in this package, and typed encode/decode around it.

Every byte on the bus goes through :mod:`cantools` and ``bodyboard.dbc``; nothing here packs bits by
hand. The DBC is the single source of truth shared by the driver, the emulator
(:mod:`hal_fakes.emulators.bodyboard`) and any bus tool (``cantools monitor``, ``candump`` with the
DBC). :class:`BodyBoardProtocol` adds what the DBC cannot say: the Python types of decoded frames,
and the rule that a frame which does not decode is *malformed* (:class:`MalformedFrame`), never a
crash.
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass
from importlib import resources
from typing import Any

import can
import cantools
import cantools.database

from mini_hw.devices.leds import RGB

DBC_FILE = "bodyboard.dbc"

LED_HEART = 0x100
LED_CHEEK = 0x101
LED_MOUTH = 0x102
LED_BRIGHTNESS = 0x103
STATUS_REQUEST = 0x110
LED_ACK = 0x180
TOUCH_STATUS = 0x200
HEARTBEAT = 0x300
BOARD_ERROR = 0x0F0

LED_COMMAND_IDS = frozenset({LED_HEART, LED_CHEEK, LED_MOUTH, LED_BRIGHTNESS})
MAX_PADS = 8
"""The status frame carries one bit per pad in an 8-bit mask."""

BOARD_TIME_WRAP_MS = 2**32
BOOT_COUNT_WRAP = 16
"""The heartbeat's boot counter has 4 bits."""


class AckStatus(enum.IntEnum):
    OK = 0
    OUT_OF_RANGE = 1
    LED_FAULT = 2


class BoardState(enum.IntEnum):
    OK = 0
    DEGRADED = 1
    FAULT = 2


class BoardErrorCode(enum.IntEnum):
    LED_OVERCURRENT = 1
    TOUCH_CALIBRATION = 2
    CAN_RX_OVERFLOW = 3
    BROWNOUT = 4

    @property
    def affects(self) -> frozenset[str]:
        """The device kinds (``"leds"``, ``"touch"``) this error concerns."""
        if self is BoardErrorCode.LED_OVERCURRENT:
            return frozenset({"leds"})
        if self is BoardErrorCode.TOUCH_CALIBRATION:
            return frozenset({"touch"})
        return frozenset({"leds", "touch"})


class MalformedFrame(ValueError):
    """A frame with a known id whose content does not decode (wrong length, value out of range)."""


@dataclass(frozen=True)
class LedAck:
    acked_id: int
    seq: int
    status: int


@dataclass(frozen=True)
class TouchStatus:
    pad_mask: int
    counter: int
    board_time_ms: int


@dataclass(frozen=True)
class Heartbeat:
    uptime_ms: int
    state: int
    firmware: tuple[int, int]
    counter: int
    boot_count: int = 0
    """Boots modulo 16 (0 from firmware that does not count them)."""


@dataclass(frozen=True)
class BoardError:
    code: int
    detail: int
    counter: int


@dataclass(frozen=True)
class LedCommand:
    """A decoded host->board LED command (what the emulator receives)."""

    frame_id: int
    seq: int
    values: dict[str, Any]


@dataclass(frozen=True)
class StatusRequest:
    seq: int


Decoded = LedAck | TouchStatus | Heartbeat | BoardError | LedCommand | StatusRequest


@functools.cache
def load_database() -> cantools.database.can.Database:
    """The body board's DBC, loaded once from the installed package."""
    text = resources.files(__package__).joinpath(DBC_FILE).read_text(encoding="utf-8")
    db = cantools.database.load_string(text, database_format="dbc")
    assert isinstance(db, cantools.database.can.Database)
    return db


class BodyBoardProtocol:
    """Encodes commands and decodes frames of the body board with the DBC."""

    def __init__(self) -> None:
        self.db = load_database()
        self._by_id = {m.frame_id: m for m in self.db.messages}

    def knows(self, frame_id: int) -> bool:
        return frame_id in self._by_id

    # -- encoding ----------------------------------------------------------------------------
    def _message(self, frame_id: int, values: dict[str, Any]) -> can.Message:
        msg = self._by_id[frame_id]
        data = msg.encode(values, strict=True)
        return can.Message(arbitration_id=frame_id, data=data, is_extended_id=False)

    def heart(self, color: RGB, bpm: float, seq: int) -> can.Message:
        return self._message(
            LED_HEART,
            {"HeartRed": color.r, "HeartGreen": color.g, "HeartBlue": color.b, "HeartBpm": round(bpm, 1), "Seq": seq},
        )

    def cheek(self, side: str, color: RGB, seq: int) -> can.Message:
        return self._message(
            LED_CHEEK,
            {
                "Side": 0 if side == "left" else 1,
                "CheekRed": color.r,
                "CheekGreen": color.g,
                "CheekBlue": color.b,
                "Seq": seq,
            },
        )

    def mouth(self, level: int, color: RGB, seq: int) -> can.Message:
        return self._message(
            LED_MOUTH,
            {"MouthLevel": level, "MouthRed": color.r, "MouthGreen": color.g, "MouthBlue": color.b, "Seq": seq},
        )

    def brightness(self, brightness: float, seq: int) -> can.Message:
        return self._message(LED_BRIGHTNESS, {"Brightness": int(round(brightness * 255)), "Seq": seq})

    def status_request(self, seq: int) -> can.Message:
        return self._message(STATUS_REQUEST, {"Seq": seq})

    def ack(self, acked_id: int, seq: int, status: int) -> can.Message:
        return self._message(LED_ACK, {"AckedId": acked_id, "Seq": seq, "AckStatus": status})

    def touch_status(self, pad_mask: int, counter: int, board_time_ms: int) -> can.Message:
        return self._message(
            TOUCH_STATUS,
            {"PadMask": pad_mask, "Counter": counter % 256, "BoardTimeMs": board_time_ms % BOARD_TIME_WRAP_MS},
        )

    def heartbeat(
        self, uptime_ms: int, state: int, firmware: tuple[int, int], counter: int, boot_count: int = 0
    ) -> can.Message:
        return self._message(
            HEARTBEAT,
            {
                "UptimeMs": uptime_ms % BOARD_TIME_WRAP_MS,
                "BoardState": state,
                "BootCount": boot_count % BOOT_COUNT_WRAP,
                "FirmwareMajor": firmware[0],
                "FirmwareMinor": firmware[1],
                "Counter": counter % 256,
            },
        )

    def board_error(self, code: int, detail: int, counter: int) -> can.Message:
        return self._message(BOARD_ERROR, {"ErrorCode": code, "ErrorDetail": detail, "ErrorCounter": counter % 256})

    # -- decoding ----------------------------------------------------------------------------
    def decode(self, message: can.Message) -> Decoded | None:
        """The typed content of ``message``; ``None`` for an id the DBC does not define.

        Raises :class:`MalformedFrame` for a known id whose data does not decode (wrong length,
        a value outside the DBC's range, an extended or remote frame on a board id).
        """
        frame_id = message.arbitration_id
        spec = self._by_id.get(frame_id)
        if spec is None or message.is_extended_id:
            return None
        if message.is_remote_frame:
            raise MalformedFrame(f"remote frame on id 0x{frame_id:03X}")
        data = bytes(message.data)
        if len(data) != spec.length:
            raise MalformedFrame(f"id 0x{frame_id:03X} ({spec.name}): {len(data)} data bytes, expected {spec.length}")
        try:
            v = spec.decode(data, decode_choices=False, scaling=True)
        except Exception as exc:  # cantools raises its own DecodeError and also ValueError/KeyError
            raise MalformedFrame(f"id 0x{frame_id:03X} ({spec.name}): {exc}") from exc
        assert isinstance(v, dict)
        for sig in spec.signals:
            value = v[sig.name]
            if not isinstance(value, int | float):
                raise MalformedFrame(f"id 0x{frame_id:03X} ({spec.name}): {sig.name} is not numeric")
            if sig.minimum is not None and sig.maximum is not None and not sig.minimum <= value <= sig.maximum:
                raise MalformedFrame(
                    f"id 0x{frame_id:03X} ({spec.name}): {sig.name}={value} outside [{sig.minimum}, {sig.maximum}]"
                )
        return self._typed(frame_id, v)

    @staticmethod
    def _typed(frame_id: int, v: dict[str, Any]) -> Decoded:
        if frame_id == LED_ACK:
            return LedAck(int(v["AckedId"]), int(v["Seq"]), int(v["AckStatus"]))
        if frame_id == TOUCH_STATUS:
            return TouchStatus(int(v["PadMask"]), int(v["Counter"]), int(v["BoardTimeMs"]))
        if frame_id == HEARTBEAT:
            return Heartbeat(
                int(v["UptimeMs"]),
                int(v["BoardState"]),
                (int(v["FirmwareMajor"]), int(v["FirmwareMinor"])),
                int(v["Counter"]),
                int(v["BootCount"]),
            )
        if frame_id == BOARD_ERROR:
            return BoardError(int(v["ErrorCode"]), int(v["ErrorDetail"]), int(v["ErrorCounter"]))
        if frame_id == STATUS_REQUEST:
            return StatusRequest(int(v["Seq"]))
        return LedCommand(frame_id, int(v["Seq"]), {k: val for k, val in v.items() if k != "Seq"})
