"""Opening a Zenoh session for a served robot or for a client of one.

Both sides are Zenoh *peers* with multicast scouting off: the server listens on one endpoint
(loopback by default), clients connect to it, and Zenoh reconnects by itself when the link comes
back. A JSON5 Zenoh config file (``zenoh_config``) is the base when given, for TLS, access control,
routers or scouting (docs/remote.md); the endpoints given on the command line or in the robot
config override its ``listen``/``connect`` lists. The shared secret (:mod:`mini_hw.zenoh_session.secret`)
is Zenoh's user/password authentication: a client connects with it, the server listens with a
dictionary holding it.
"""

from __future__ import annotations

import json
from pathlib import Path

import zenoh

from mini_hw.errors import DeviceInitError
from mini_hw.zenoh_session.secret import USER, DictionaryFile


def priority(bulk: bool) -> zenoh.Priority:
    """The Zenoh priority of a publication: ``DATA_LOW`` for large, high-rate payloads (camera
    frames), ``DATA`` (Zenoh's and rmw_zenoh's default) for everything else. Each priority has its
    own transmission queue, so when a slow subscriber backs the link up with frames, a small message
    is not dropped behind them (head-of-line blocking; ``docs/ros2_wire.md``). ``mini serve`` and
    ``mini ros2`` both choose by it."""
    return zenoh.Priority.DATA_LOW if bulk else zenoh.Priority.DATA


def zenoh_config(
    *, listen: list[str] | None = None, connect: list[str] | None = None, config_file: str | None = None,
    device: str = "zenoh", secret: str | None = None, lease_s: float | None = None,
    max_message_bytes: int | None = None,
) -> zenoh.Config:
    """A peer config listening on / connecting to the given endpoints.

    ``secret`` is the password this side connects with; ``lease_s`` is the lease it announces,
    i.e. how soon the other side gives up on it when it falls silent; ``max_message_bytes`` the
    largest message this side reassembles from its peers (Zenoh's default: 1 GiB).
    """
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
        if secret is not None:
            config.insert_json5("transport/auth/usrpwd/user", json.dumps(USER))
            config.insert_json5("transport/auth/usrpwd/password", json.dumps(secret))
        if max_message_bytes is not None:
            config.insert_json5("transport/link/rx/max_message_size", str(int(max_message_bytes)))
        if lease_s is not None:
            config.insert_json5("transport/link/tx/lease", str(round(lease_s * 1000)))
    except zenoh.ZError as exc:
        raise DeviceInitError(device, f"bad Zenoh endpoint in {listen or connect}: {exc}") from None
    return config


def open_session(config: zenoh.Config, device: str = "zenoh", *, require_secret: str | None = None) -> zenoh.Session:
    """Open a session; a Zenoh failure becomes one :class:`DeviceInitError` line.

    With ``require_secret``, whoever connects to this session must present it (the listening
    side's usrpwd dictionary, which exists on disk only while the session opens).
    """
    try:
        if require_secret is None:
            return zenoh.open(config)
        with DictionaryFile(require_secret) as dictionary:
            config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(dictionary)))
            return zenoh.open(config)
    except zenoh.ZError as exc:
        raise DeviceInitError(device, f"cannot open a Zenoh session: {exc}") from None
