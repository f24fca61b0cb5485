"""Zenoh endpoints (``proto/host:port``) without importing Zenoh, so ``mini --help`` works
without the ``zenoh`` extra installed."""

from __future__ import annotations

import ipaddress

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def is_loopback_endpoint(endpoint: str) -> bool:
    """Whether a Zenoh endpoint stays on this machine."""
    _, _, address = endpoint.partition("/")
    host = address.rsplit(":", 1)[0].strip("[]").split("#", 1)[0]
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
