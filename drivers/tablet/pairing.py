"""Who may use the tablet page: the pairing token, and the Host and Origin a request may carry.

The robot makes a random token (:func:`secrets.token_urlsafe`) and prints the page's URL with it;
every request but the page's static script and style must carry it, compared in constant time
(:func:`hmac.compare_digest`). ``Host`` must be an IP address, ``localhost``, this machine's name
(or ``<name>.local``) or a configured name, so a DNS-rebinding page (``http://evil.example`` made
to resolve to the robot) is refused; an ``Origin``, when a browser sends one, must be the page's
own (``http://<allowed host>:<port>``), so no other page can post a choice, even a
``text/plain`` one that needs no CORS preflight.
"""

from __future__ import annotations

import hmac
import ipaddress
import os
import secrets
import socket
from pathlib import Path
from urllib.parse import urlsplit

from drivers.tablet.params import token_problem

TOKEN_BYTES = 24
"""Random bytes of a new token (32 URL-safe characters, 192 bits)."""


def new_token() -> str:
    return secrets.token_urlsafe(TOKEN_BYTES)


def load_or_create_token(path: Path) -> str:
    """The token kept in ``path``; made (mode 0600, only this user may read it) when absent.

    Raises ``OSError`` when it cannot be read or written and ``ValueError`` when the file does
    not hold a token.
    """
    try:
        text = path.read_text(encoding="ascii").strip()
    except FileNotFoundError:
        token = new_token()
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(token + "\n")
        return token
    except UnicodeDecodeError:
        raise ValueError(f"{path} does not hold a pairing token (not ASCII)") from None
    why = token_problem(text)
    if why is not None:
        raise ValueError(f"{path} does not hold a pairing token: it {why}")
    return text


def token_matches(expected: str, given: str | None) -> bool:
    """Whether ``given`` is the token, in time independent of where they differ."""
    if given is None:
        return False
    return hmac.compare_digest(expected.encode("ascii"), given.encode("utf-8", "surrogateescape"))


class HostPolicy:
    """The names the page may be reached by, and the origin its requests come from."""

    def __init__(self, port: int, extra_hosts: tuple[str, ...] = ()) -> None:
        self.port = port
        name = socket.gethostname().lower()
        self.names = {"localhost", name, f"{name}.local", *(h.lower() for h in extra_hosts)}

    def host_allowed(self, host_header: str | None) -> bool:
        """Whether a ``Host`` header names this server (an IP address or an allowed name)."""
        host = _hostname(host_header)
        return host is not None and (host in self.names or _is_ip(host))

    def origin_allowed(self, origin: str | None) -> bool:
        """Whether an ``Origin`` is the page's own (absent: not a browser's cross-site request)."""
        if origin is None:
            return True
        try:
            parts = urlsplit(origin)
            port = parts.port
        except ValueError:
            return False
        if parts.scheme != "http" or parts.path or parts.query or (port or 80) != self.port:
            return False
        return self.host_allowed(parts.netloc)


def _hostname(host_header: str | None) -> str | None:
    """The host part of a ``Host`` value, lower case; ``None`` when it is not a valid one."""
    if not host_header or len(host_header) > 260 or not host_header.isascii():
        return None
    try:
        parts = urlsplit("//" + host_header)
        parts.port  # noqa: B018 - raises ValueError on a bad port
    except ValueError:
        return None
    if parts.username is not None or parts.path or parts.query or parts.fragment or not parts.hostname:
        return None
    return parts.hostname.lower()


def _is_ip(host: str) -> bool:
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True
