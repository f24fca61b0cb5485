"""Opening a Zenoh session for a served robot or for a client of one.

Both sides are Zenoh *peers* with multicast scouting off: the server listens on one endpoint
(loopback by default), clients connect to it, and Zenoh reconnects by itself when the link comes
back. A JSON5 Zenoh config file (``zenoh_config``) is the base when given, for TLS, access control,
routers or scouting (docs/remote.md); the endpoints given on the command line or in the robot
config override its ``listen``/``connect`` lists.
"""

from __future__ import annotations

import json
from pathlib import Path

import zenoh

from mini_hw.errors import DeviceInitError


def zenoh_config(
    *, listen: list[str] | None = None, connect: list[str] | None = None, config_file: str | None = None,
    device: str = "zenoh",
) -> zenoh.Config:
    """A peer config listening on / connecting to the given endpoints."""
    if config_file:
        if not Path(config_file).is_file():
            raise DeviceInitError(device, f"Zenoh config file {config_file!r} not found")
        try:
            config = zenoh.Config.from_file(config_file)
        except zenoh.ZError as exc:
            raise DeviceInitError(device, f"Zenoh config file {config_file!r} is invalid: {exc}") from None
    else:
        config = zenoh.Config()
        config.insert_json5("scouting/multicast/enabled", "false")
    try:
        config.insert_json5("mode", '"peer"')
        if listen is not None:
            config.insert_json5("listen/endpoints", json.dumps(listen))
        if connect is not None:
            config.insert_json5("connect/endpoints", json.dumps(connect))
    except zenoh.ZError as exc:
        raise DeviceInitError(device, f"bad Zenoh endpoint in {listen or connect}: {exc}") from None
    return config


def open_session(config: zenoh.Config, device: str = "zenoh") -> zenoh.Session:
    """Open a session; a Zenoh failure becomes one :class:`DeviceInitError` line."""
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        raise DeviceInitError(device, f"cannot open a Zenoh session: {exc}") from None
