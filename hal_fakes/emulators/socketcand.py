"""A CAN bus that several processes share: a socketcand server on loopback TCP.

python-can's ``virtual`` bus lives inside one process, so the robot (``mini run``) and the body
board emulator, two processes, need a bus between them. This is the server side of the
`socketcand <https://github.com/linux-can/socketcand>`_ ASCII protocol, the one python-can's
``socketcand`` interface speaks as a client: the server greets ``< hi >``; a client ``< open CH >``
-s a channel and switches to ``< rawmode >``; then it sends ``< send ID LEN B0 B1 ... >`` and
receives ``< frame ID SECS.USECS HEXDATA >``. Every frame a client sends is relayed to every other
client on the same channel, which is what a CAN bus does. No kernel ``vcan`` needed (it is absent
in most containers), no multicast beacon (python-can does not need it with host and port given),
and it listens on loopback only.

A client joining the bus sees frames from ``JOIN_QUIET_S`` after its ``rawmode`` ``< ok >`` on: the
client compares that reply with an exact string, so a frame glued to it would fail its handshake.

Run it as a process (prints ``HOST:PORT``; stop it with SIGINT/SIGTERM)::

    python -m hal_fakes.emulators.socketcand [--port 0]
"""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import os
import select
import signal
import socket
import sys
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import FrameType, TracebackType

from mini_hw.clock import Clock, MonotonicClock

JOIN_QUIET_S = 0.05
MAX_LINE = 256
"""Longest protocol element kept; a client sending more without ``>`` is cut off (it is broken)."""


@dataclass
class _Client:
    sock: socket.socket
    buffer: bytes = b""
    channel: str | None = None
    raw_since: float | None = None
    out: bytearray = field(default_factory=bytearray)


@dataclass
class HubStats:
    clients: int = 0
    frames_in: int = 0
    frames_out: int = 0
    bad_messages: int = 0


def _loopback(host: str) -> None:
    try:
        ok = ipaddress.ip_address(host).is_loopback
    except ValueError:
        ok = host == "localhost"
    if not ok:
        raise ValueError(f"the socketcand hub listens on loopback only, not {host!r}")


class SocketcandHub:
    """The bus: a socketcand server relaying frames between its clients, in one thread."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, clock: Clock | None = None) -> None:
        _loopback(host)
        self.clock: Clock = clock if clock is not None else MonotonicClock()
        self.stats = HubStats()
        self._server = socket.create_server((host, port))
        self._server.setblocking(False)
        self._clients: dict[socket.socket, _Client] = {}
        self._wake_r, self._wake_w = os.pipe()
        self._stopping = False
        self._thread: threading.Thread | None = None

    @property
    def address(self) -> tuple[str, int]:
        host, port = self._server.getsockname()[:2]
        return str(host), int(port)

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self) -> SocketcandHub:
        if self._thread is None:
            self._thread = threading.Thread(target=self.serve_forever, name="socketcand-hub", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stopping = True
        with contextlib.suppress(OSError):
            os.write(self._wake_w, b"x")
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(2.0)
        for client in list(self._clients.values()):
            self._drop(client)
        self._server.close()

    def __enter__(self) -> SocketcandHub:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()

    # -- the server loop ---------------------------------------------------------------------
    def serve_forever(self) -> None:
        while not self._stopping:
            by_fd = {client.sock.fileno(): client for client in self._clients.values()}
            server_fd = self._server.fileno()
            readers = [server_fd, self._wake_r, *by_fd]
            writers = [fd for fd, c in by_fd.items() if c.out]
            try:
                readable, writable, _ = select.select(readers, writers, [], 0.5)
            except (OSError, ValueError):
                if self._stopping:
                    return
                raise
            for fd in writable:
                if fd in by_fd and by_fd[fd].sock in self._clients:
                    self._flush(by_fd[fd])
            for fd in readable:
                if fd == server_fd:
                    self._accept()
                elif fd == self._wake_r:
                    os.read(self._wake_r, 64)
                elif fd in by_fd and by_fd[fd].sock in self._clients:
                    self._read(by_fd[fd])

    def _accept(self) -> None:
        try:
            sock, _ = self._server.accept()
        except OSError:
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        client = _Client(sock)
        self._clients[sock] = client
        self.stats.clients += 1
        self._queue(client, "< hi >")

    def _drop(self, client: _Client) -> None:
        self._clients.pop(client.sock, None)
        with contextlib.suppress(OSError):
            client.sock.close()

    def _queue(self, client: _Client, text: str) -> None:
        client.out += text.encode("ascii")
        if len(client.out) > 1 << 20:  # a client that stopped reading: cut it off, bounded memory
            self._drop(client)
            return
        self._flush(client)

    def _flush(self, client: _Client) -> None:
        try:
            sent = client.sock.send(client.out)
        except BlockingIOError:
            return
        except OSError:
            self._drop(client)
            return
        del client.out[:sent]

    def _read(self, client: _Client) -> None:
        try:
            data = client.sock.recv(65536)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._drop(client)
            return
        client.buffer += data
        while True:
            start = client.buffer.find(b"<")
            if start < 0:
                client.buffer = b""
                return
            end = client.buffer.find(b">", start)
            if end < 0:
                client.buffer = client.buffer[start:]
                if len(client.buffer) > MAX_LINE:
                    self.stats.bad_messages += 1
                    client.buffer = b""
                return
            element = client.buffer[start + 1 : end].decode("ascii", "replace").split()
            client.buffer = client.buffer[end + 1 :]
            self._handle(client, element)
            if client.sock not in self._clients:
                return

    def _handle(self, client: _Client, words: list[str]) -> None:
        if not words:
            self.stats.bad_messages += 1
            return
        command = words[0]
        if command == "open" and len(words) == 2 and client.channel is None:
            client.channel = words[1]
            self._queue(client, "< ok >")
        elif command == "rawmode" and client.channel is not None and client.raw_since is None:
            self._queue(client, "< ok >")
            client.raw_since = self.clock.now()
        elif command == "send" and client.raw_since is not None:
            self._relay(client, words[1:])
        else:
            self.stats.bad_messages += 1
            self._queue(client, "< error unknown command >") if client.raw_since is None else None

    def _relay(self, sender: _Client, args: list[str]) -> None:
        try:
            can_id = int(args[0], 16)
            length = int(args[1], 16)
            payload = bytes(int(b, 16) for b in args[2 : 2 + length])
        except (IndexError, ValueError):
            self.stats.bad_messages += 1
            return
        if len(payload) != length or length > 8 or can_id > 0x1FFFFFFF:
            self.stats.bad_messages += 1
            return
        self.stats.frames_in += 1
        now = self.clock.now()
        ident = f"{can_id:03X}" if len(args[0]) <= 3 else f"{can_id:08X}"
        frame = f"< frame {ident} {now:.6f} {payload.hex().upper()} >"
        for client in list(self._clients.values()):
            if client is sender or client.channel != sender.channel or client.raw_since is None:
                continue
            if now - client.raw_since < JOIN_QUIET_S:
                continue
            self.stats.frames_out += 1
            self._queue(client, frame)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hal_fakes.emulators.socketcand",
                                     description="A CAN bus on loopback TCP that processes share (socketcand).")
    parser.add_argument("--host", default="127.0.0.1", help="loopback address to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=0, help="TCP port (default 0: any free port, printed)")
    args = parser.parse_args(argv)
    try:
        hub = SocketcandHub(args.host, args.port)
    except (ValueError, OSError) as exc:
        print(f"socketcand hub: {exc}", file=sys.stderr)
        return 2

    def stop(signum: int, frame: FrameType | None) -> None:
        hub._stopping = True
        with contextlib.suppress(OSError):
            os.write(hub._wake_w, b"x")

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    host, port = hub.address
    print(f"{host}:{port}", flush=True)
    try:
        hub.serve_forever()
    finally:
        hub.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
