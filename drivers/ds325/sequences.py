"""The extension-unit writes that start and stop the DS325's depth sensor and its 850 nm emitter.

Each step is one ``UVCIOC_CTRL_QUERY`` on extension unit 6, selector 2, with a 7-byte payload:
``SET_CUR`` writes the payload, ``GET_CUR`` reads the control back (the camera's answer is not
used; the reference drivers issue it to pace the sequence). The bytes are the device's, as
published by the Apache-2.0 projects SIProp/openni2ds325 (``DepthDS325Stream.cpp``) and
AdamPoloha/SoftKinetic-DS325_Python3-only; the references send one step per captured depth frame
after ``VIDIOC_STREAMON``, and so does the driver. No firmware is uploaded.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.ds325.v4l2 import UVC_GET_CUR, UVC_SET_CUR

XU_UNIT = 6
XU_SELECTOR = 2
XU_PAYLOAD_SIZE = 7


@dataclass(frozen=True)
class XuStep:
    """One extension-unit query: ``query`` is ``UVC_SET_CUR`` or ``UVC_GET_CUR``."""

    query: int
    payload: bytes

    def __post_init__(self) -> None:
        if self.query not in (UVC_SET_CUR, UVC_GET_CUR) or len(self.payload) != XU_PAYLOAD_SIZE:
            raise ValueError(f"bad extension-unit step {self.query:#x} {self.payload.hex()}")


def _set(register: int, low: int = 0, high: int = 0) -> XuStep:
    """``SET_CUR`` of a sensor register: ``12 <register> 00 <low> <high> 00 00``."""
    return XuStep(UVC_SET_CUR, bytes([0x12, register, 0x00, low, high, 0x00, 0x00]))


def _set_get(*head: int) -> tuple[XuStep, XuStep]:
    """A ``SET_CUR`` of a command and the ``GET_CUR`` that follows it."""
    payload = bytes([*head, *([0] * (XU_PAYLOAD_SIZE - len(head)))])
    return XuStep(UVC_SET_CUR, payload), XuStep(UVC_GET_CUR, payload)


START_SEQUENCE: tuple[XuStep, ...] = (
    *(_set_get(0x86) * 5),
    *_set_get(0x92, 0x21),
    _set(0x1A),
    _set(0x1B),
    _set(0x13, 0x04),
    _set(0x14, 0x00, 0x2C),
    _set(0x15, 0x01),
    _set(0x16),
    _set(0x17, 0xEF),
    _set(0x18),
    _set(0x19, 0x3F, 0x01),
    _set(0x1A, 0x00, 0x04),
    _set(0x1B, 0x00, 0x01),
    _set(0x1B, 0x00, 0x05),
    _set(0x1B, 0x00, 0x0D),
    _set(0x1C, 0x05),
    _set(0x20, 0xB0, 0x04),
    _set(0x27, 0x06, 0x01),
    _set(0x28, 0x4D, 0x01),
    _set(0x29, 0xF0),
    _set(0x2A, 0x4D, 0x01),
    _set(0x30),
    _set(0x31),
    _set(0x32),
    _set(0x3C, 0x2F),
    _set(0x3D, 0xE7, 0x03),
    _set(0x3E, 0x0F),
    _set(0x3F, 0x0F),
    _set(0x40, 0xE8, 0x03),
    _set(0x43, 0x09, 0x01),
    _set(0x1E, 0x09, 0x82),
    _set(0x1D, 0x19, 0x01),
    _set(0x44, 0x1E),
    _set(0x1B, 0x00, 0x0D),
    _set(0x1B, 0x00, 0x4D),
    _set(0x45, 0x01, 0x01),
    _set(0x46, 0x02),
    _set(0x47, 0x32),
    _set(0x2F, 0x60),
    _set(0x00, 0x0C, 0x0C),
    _set(0x01, 0x0C, 0x0C),
    _set(0x2F, 0x60),
    _set(0x03),
    _set(0x04, 0x30),
    _set(0x05, 0x60),
    _set(0x06, 0x90),
    _set(0x07),
    _set(0x08),
    _set(0x09),
    _set(0x0A),
    _set(0x02),
    _set(0x0B, 0x60, 0xEA),
    _set(0x0C),
    _set(0x0D, 0x40, 0x47),
    _set(0x0E),
    _set(0x0F),
    _set(0x10),
    _set(0x11, 0xE0, 0x01),
    _set(0x12, 0x04),
    _set(0x1A, 0x00, 0x14),
    _set(0x33, 0xF0, 0x70),
    _set(0x4A, 0x02),
    _set(0x1A, 0x80, 0x14),
    _set(0x1A, 0xC0, 0x14),
    *_set_get(0x92, 0x21),
    *_set_get(0x92, 0x35),
    *_set_get(0x92, 0x36),
    *_set_get(0x92, 0x35),
)
"""82 steps: reset, then the sensor's registers, then the commands that start the emitter."""

STOP_SEQUENCE: tuple[XuStep, ...] = (
    *_set_get(0x86),
    _set(0x1A),
    _set(0x1B),
    _set(0x4B),
)
"""5 steps that stop the sensor and switch the emitter off."""
