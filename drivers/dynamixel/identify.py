"""Who is on a Dynamixel bus at open: every configured joint's servo, and its model."""

from __future__ import annotations

from collections.abc import Mapping

from drivers.dynamixel.bus import DynamixelBus
from drivers.dynamixel.codec import CODECS
from drivers.dynamixel.control_table import ControlTable
from drivers.dynamixel.errors import DynamixelTimeoutError
from drivers.dynamixel.params import DynamixelParams
from mini_hw.errors import DeviceInitError, HalError


def identify(
    bus: DynamixelBus, ids: Mapping[str, int], table: ControlTable, params: DynamixelParams, device: str
) -> dict[str, int]:
    """PING every configured servo; return joint -> model number, or name what is missing and what answers."""
    missing = []
    models: dict[str, int] = {}
    codec = CODECS[table.protocol]
    for joint, dxl_id in ids.items():
        try:
            models[joint] = bus.model_number(dxl_id)
        except DynamixelTimeoutError:
            missing.append(joint)
    if missing:
        # Protocol 2.0 scans the whole bus with one broadcast PING; 1.0 must PING one id at a
        # time, so it only looks a little beyond the configured ids.
        try:
            found = bus.scan(codec.identify_scan_ids(ids.values()))
        except HalError:
            found = {}
        seen = ", ".join(f"{i} (model {m})" for i, m in found.items()) or "none"
        names = ", ".join(f"{j!r} (id {ids[j]})" for j in missing)
        raise DeviceInitError(
            device,
            f"no answer from joints {names} on {params.port!r} at {params.baudrate} baud "
            f"(protocol {codec.version}); ids that answer: {seen}",
        )
    if params.check_model:
        for joint, model in models.items():
            if table.model_name(model) is None:
                known = ", ".join(f"{n} ({m})" for m, n in table.models.items())
                raise DeviceInitError(
                    device,
                    f"joint {joint!r} (id {ids[joint]}) reports model number {model}, which the "
                    f"{table.name!r} control table does not list (known: {known}); set check_model = false "
                    "to accept it",
                )
    return models
