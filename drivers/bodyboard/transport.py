"""Opening the body board's python-can bus, and telling when the bus is gone.

Two habits of python-can's ``socketcand`` client shape this module (python-can 4.x):

- it retries a refused connection in a busy loop for 10 s (``connect_to_server``), so
  :func:`open_bus` first probes the server with one plain TCP connection and fails at once when
  nothing listens, and python-can's own connection is made once (:func:`connect_once`, put in place
  of its loop): a server dying between the probe and that connection (the link reopens the bus
  the moment the old connection closes, while a killed server's listener is still closing) made
  the reader spin at a whole core for the whole 10 s, starving the decision loop's thread;
- when the server closes the connection, its ``recv`` reads ``b""`` and returns "no frame" (it
  raises nothing: a closed connection looks like a quiet bus), and busily: the closed socket is
  always readable, so ``recv(timeout)`` polls it at a whole core until the timeout (the link's
  reader, calling it again and again, starved the decision loop's thread of its process until
  the heartbeat timeout). Its ``send`` raises the socket's own ``BrokenPipeError`` /
  ``ConnectionResetError``, not a ``can.CanError``. :data:`TRANSPORT_ERRORS` is what the link
  catches around every call into python-can; :func:`closed_by_peer` sees the close itself, after
  a receive that brought nothing; and :func:`hides_a_closed_connection` says for which interfaces
  a silent board must also be taken as a possibly lost bus (a server that hangs without closing).

Either way the link reaches the same place: the bus is dropped, reported once, and reopened every
``reconnect_interval_s`` (:mod:`drivers.bodyboard.link`).
"""

from __future__ import annotations

import logging
import socket
from typing import Any

import can
from can.interfaces.socketcand import socketcand as _socketcand

from drivers.bodyboard.params import BodyBoardParams
from mini_hw.errors import DeviceInitError

# python-can's socketcand client logs every failed receive at ERROR with the whole traceback, then
# raises it to the link, which reports it once as the device's fault in one line (describe()); its
# own copy would put a traceback in the robot's journal at every lost bus.
logging.getLogger("can.interfaces.socketcand").setLevel(logging.CRITICAL)


def connect_once(sock: socket.socket, host: str, port: int) -> None:
    """One connection attempt, in place of python-can's ``connect_to_server`` (which retries a
    refused connection in a busy loop for 10 s): the link reopens a lost bus at its own pace
    (``reconnect_interval_s``), and a refusal is an :class:`OSError` that :func:`open_bus` reports."""
    sock.connect((host, port))


_socketcand.connect_to_server = connect_once  # python-can 4.x (pinned <5) looks it up at each open

TRANSPORT_ERRORS: tuple[type[Exception], ...] = (can.CanError, OSError, ValueError)
"""What a python-can call can raise when the transport fails: its own errors, and the socket's
(``BrokenPipeError``, ``ConnectionResetError``, ``TimeoutError``... are ``OSError``); ``ValueError``
for an operation on a closed socket."""



def hides_a_closed_connection(params: BodyBoardParams) -> bool:
    """Whether the bus is a network client that reads a closed connection as silence (a server
    address is configured): then a board that stops sending heartbeats is also a reason to reopen
    the bus, since the link cannot tell a dead board from a dead server."""
    return params.host is not None


def closed_by_peer(bus: can.BusABC) -> bool:
    """Whether the server closed ``bus``'s connection (socketcand: the socket reads end of file).

    python-can's socketcand bus keeps its socket private (``_SocketCanDaemonBus__socket``,
    python-can 4.x, pinned ``<5``) and has no ``fileno()``; a bus without such a socket (another
    interface, another python-can) is never "closed" here, and the heartbeat timeout still finds a
    dead server, only later. A peek without waiting: data pending or none yet is an open
    connection, ``b""`` is the server's close, and a socket error is a lost connection too."""
    sock = getattr(bus, "_SocketCanDaemonBus__socket", None)
    if not isinstance(sock, socket.socket):
        return False
    try:
        return sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
    except (BlockingIOError, InterruptedError):
        return False
    except OSError:
        return True


def describe(exc: BaseException) -> str:
    """``exc`` as one line: python-can's socketcand errors carry the formatted traceback of their
    cause in their message (``"Failed to receive: [Errno 104] ...  Traceback (most recent call
    last): ..."``); a HAL error and the log say only the first part."""
    text = str(exc).split("Traceback (most recent call last)", 1)[0]
    return " ".join(text.split()) or type(exc).__name__


def open_bus(params: BodyBoardParams, name: str) -> can.BusABC:
    """The python-can bus of ``params``; :class:`DeviceInitError` (one line) when it cannot be opened."""
    kwargs: dict[str, Any] = {"interface": params.interface, "channel": params.channel}
    if params.bitrate is not None:
        kwargs["bitrate"] = params.bitrate
    if params.host is not None and params.port is not None:
        kwargs.update(host=params.host, port=params.port)
        probe_server(params.host, params.port, params.open_timeout_s, name)
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError) as exc:  # TRANSPORT_ERRORS, or no such interface
        raise DeviceInitError(
            name, f"cannot open CAN interface {params.interface!r} channel {params.channel!r}: {describe(exc)}"
        ) from exc


def probe_server(host: str, port: int, timeout_s: float, name: str) -> None:
    """Fail fast when a network bus's server is down (python-can would spin for 10 s)."""
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        raise DeviceInitError(name, f"no CAN server at {host}:{port}: {exc}") from exc
