"""Errors of the Dynamixel driver; each names the device and, where one is to blame, the joint."""

from __future__ import annotations

from mini_hw.errors import DeviceOperationError, DeviceTimeoutError


class DynamixelTimeoutError(DeviceTimeoutError):
    """Servos did not answer within the timeout, after every retry; ``ids`` are the silent ones."""

    def __init__(self, device: str, message: str, ids: tuple[int, ...] = ()) -> None:
        self.ids = ids
        super().__init__(device, message)


class DynamixelStatusError(DeviceOperationError):
    """A servo answered with an error in its status packet (bad instruction, range, access...)."""

    def __init__(self, device: str, message: str, dxl_id: int, error: int) -> None:
        self.dxl_id = dxl_id
        self.error = error
        super().__init__(device, message)


class DynamixelHardwareError(DeviceOperationError):
    """A servo raised its hardware-alert flag (overheating, overload, voltage...).

    Not raised by reads (their data is still valid): it is the ``error`` of the fault event and
    the reason :meth:`health` gives. The servo usually turns its torque off until rebooted.
    """

    def __init__(self, device: str, message: str, dxl_id: int, bits: int) -> None:
        self.dxl_id = dxl_id
        self.bits = bits
        super().__init__(device, message)


class DynamixelProtocolError(DeviceOperationError):
    """A reply that parsed but made no sense (wrong data length, unexpected id)."""
