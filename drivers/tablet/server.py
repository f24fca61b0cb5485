"""The tablet's HTTP server: serves the page, the screens and the media; takes choices and touches.

Standard library only (:class:`http.server.ThreadingHTTPServer`), hardened for a shared Wi-Fi:

- every request must come to an allowed ``Host``, from the page's own ``Origin`` (when a browser
  says one) and with the pairing token (:mod:`drivers.tablet.pairing`); a POST must carry the
  token in the ``X-Mini-Token`` header, which no cross-site "simple" request can set;
- the kernel queues ``listen_backlog`` connections; at most ``max_connections`` are handled at
  once (one thread each), further ones get an immediate 503;
- a client must send its whole request within ``client_timeout_s`` (a total deadline, not per
  read, so a slow-loris client trickling one byte at a time is cut off too);
- numbers in headers are parsed as ASCII only (:mod:`drivers.tablet.http_fields`), bodies by
  :mod:`drivers.tablet.schema`; what is refused is a 4xx with a one-line JSON error, counted on
  the board. No request is answered 500: an unexpected error in the handler is a 503, counted as
  a handler error and logged with its traceback, and never a fault of the robot.

The server talks to the device only through the :class:`~drivers.tablet.board.ScreenBoard`.
"""

from __future__ import annotations

import contextlib
import http.server
import io
import json
import mimetypes
import socket
import socketserver
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote

from drivers.tablet.assets import STATIC_TYPES, PageAssets, resolve_media
from drivers.tablet.board import ScreenBoard
from drivers.tablet.http_fields import BadRequest, parse_content_length, parse_range, parse_version
from drivers.tablet.pairing import HostPolicy, token_matches
from drivers.tablet.schema import MAX_BODY_BYTES, parse_choice, parse_touch

TOKEN_HEADER = "X-Mini-Token"
MAX_QUERY_FIELDS = 8
_CHUNK = 64 * 1024
CSP = (
    "default-src 'self'; img-src 'self'; media-src 'self'; connect-src 'self'; object-src 'none'; "
    "base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)
_BUSY_BODY = b'{"error": "too many connections, try again"}'
_BUSY = (
    b"HTTP/1.0 503 Service Unavailable\r\nContent-Type: application/json\r\nRetry-After: 1\r\n"
    b"Content-Length: %d\r\nConnection: close\r\n\r\n%s" % (len(_BUSY_BODY), _BUSY_BODY)
)
_PUBLIC = ("/favicon.ico", *(f"/static/{name}" for name in STATIC_TYPES))
"""Paths served without the token: the same bytes for everyone, shipped in the package."""


@dataclass(frozen=True)
class Site:
    """Everything a request handler needs, and nothing of the device."""

    board: ScreenBoard
    assets: PageAssets
    media_root: Path
    token: str
    hosts: HostPolicy
    poll_timeout_s: float
    client_timeout_s: float


class TabletServer(http.server.ThreadingHTTPServer):
    """A threading HTTP server with a real backlog and a cap on the connections handled at once."""

    daemon_threads = True
    timeout = 0.1  # handle_request() returns after this long without a connection: the worker's step

    def __init__(self, address: tuple[str, int], site: Site, *, max_connections: int, backlog: int) -> None:
        self.site = site
        self.request_queue_size = backlog
        self._slots = threading.BoundedSemaphore(max_connections)
        if ":" in address[0]:
            self.address_family = socket.AF_INET6
        super().__init__(address, _Handler)

    def server_bind(self) -> None:
        # HTTPServer.server_bind looks the host name up (socket.getfqdn), which can hang for
        # seconds on a robot without DNS; the name is not needed.
        socketserver.TCPServer.server_bind(self)
        host, port = self.server_address[:2]
        self.server_name = str(host)
        self.server_port = int(port)

    def process_request(self, request: Any, client_address: Any) -> None:
        if not self._slots.acquire(blocking=False):
            self._refuse_busy(request)
            return
        try:
            super().process_request(request, client_address)
        except RuntimeError:  # no thread could be started
            self._slots.release()
            self._refuse_busy(request)

    def process_request_thread(self, request: Any, client_address: Any) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._slots.release()

    def _refuse_busy(self, request: socket.socket) -> None:
        with contextlib.suppress(OSError):
            request.setblocking(False)
            request.send(_BUSY)  # a fresh socket's send buffer is empty: this never blocks
        self.site.board.reject("503 too many connections")
        self.shutdown_request(request)

    def handle_error(self, request: Any, client_address: Any) -> None:
        exc = sys.exc_info()[1]
        if exc is not None and not isinstance(exc, ConnectionError | TimeoutError):
            self.site.board.handler_error(exc)


class _DeadlineReader(io.RawIOBase):
    """Reads a socket until a total deadline, whatever the pace of the bytes."""

    def __init__(self, sock: socket.socket, timeout_s: float) -> None:
        self._sock = sock
        self._timeout_s = timeout_s
        self._deadline = time.monotonic() + timeout_s

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Any) -> int:
        left = self._deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"the request was not sent within {self._timeout_s} s")
        self._sock.settimeout(left)
        try:
            return self._sock.recv_into(buffer)
        finally:
            self._sock.settimeout(self._timeout_s)  # for the answer's writes


class _Handler(http.server.BaseHTTPRequestHandler):
    server: TabletServer
    timeout = None  # setup() applies the site's client_timeout_s
    server_version = "MiniTablet/2"
    sys_version = ""
    default_request_version = "HTTP/1.0"  # so that even an unparsable request gets a status line

    def parse_request(self) -> bool:
        if not super().parse_request():
            return False
        if self.request_version == "HTTP/0.9":  # "GET /path": no headers, so no Host, no token
            self.request_version = "HTTP/1.0"
            self.send_error(400, "HTTP/0.9 requests are not served")
            return False
        return True

    def setup(self) -> None:
        timeout = self.server.site.client_timeout_s
        self.connection = self.request
        self.connection.settimeout(timeout)
        super().setup()
        plain = self.rfile
        self.rfile = io.BufferedReader(_DeadlineReader(self.connection, timeout))
        plain.close()

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        # Only http.server's own checks come here (malformed request line, unknown method, header
        # too long): count them with the driver's refusals, and never answer 5xx for a client's bytes.
        code = {501: 405, 505: 400}.get(code, code)
        self.server.site.board.reject(f"{code} {message or ''} (request {self.requestline!r:.80})".strip())
        super().send_error(code, message, explain)

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        pass  # every refusal is counted and logged by the board

    def do_GET(self) -> None:
        self._dispatch(self._get)

    def do_HEAD(self) -> None:
        self._dispatch(self._get)

    def do_POST(self) -> None:
        self._dispatch(self._post)

    # -- dispatch ------------------------------------------------------------------------------
    def _dispatch(self, fn: Callable[[str, dict[str, list[str]]], None]) -> None:
        site = self.server.site
        raw_path, _, raw_query = self.path.partition("?")
        client: str | None = None
        started = False
        try:
            path = unquote(raw_path, errors="strict")
            try:
                query = parse_qs(raw_query, max_num_fields=MAX_QUERY_FIELDS, errors="strict")
            except (ValueError, UnicodeDecodeError):
                raise BadRequest("malformed query string") from None
            self._check_access(path, query)
            client = query.get("client", [None])[0]
            if client is not None and len(client) > 64:
                client = client[:64]
            site.board.request_started(client)
            started = True
            fn(path, query)
        except BadRequest as exc:
            site.board.reject(f"{self.command} {raw_path[:80]!r}: {exc}")
            self._send_json({"error": str(exc)}, exc.status)
        except UnicodeDecodeError:
            site.board.reject(f"{self.command} {raw_path[:80]!r}: path is not UTF-8")
            self._send_json({"error": "the path is not UTF-8"}, 400)
        except (ConnectionError, TimeoutError):
            pass
        except Exception as exc:  # noqa: BLE001 - a bug answers 503 and is counted; the server goes on
            site.board.handler_error(exc)
            with contextlib.suppress(OSError):
                self._send_json({"error": "the tablet could not answer this request (counted as a handler error)"}, 503)
        finally:
            if started:
                site.board.request_finished(client)

    def _check_access(self, path: str, query: dict[str, list[str]]) -> None:
        site = self.server.site
        if not site.hosts.host_allowed(self.headers.get("Host")):
            raise BadRequest(f"Host {self.headers.get('Host')!r:.80} is not this robot's", 403)
        if not site.hosts.origin_allowed(self.headers.get("Origin")):
            raise BadRequest(f"requests from {self.headers.get('Origin')!r:.80} are not allowed", 403)
        if path in _PUBLIC and self.command != "POST":
            return
        given = self.headers.get(TOKEN_HEADER)
        if given is None and self.command != "POST":
            given = query.get("token", [None])[0]
        if not token_matches(site.token, given):
            what = "missing" if given is None else "wrong"
            raise BadRequest(f"pairing token {what}: open the address the robot printed", 401)

    # -- GET -----------------------------------------------------------------------------------
    def _get(self, path: str, query: dict[str, list[str]]) -> None:
        site = self.server.site
        if path in ("/", "/index.html"):
            self._send(200, site.assets.index_html, "text/html; charset=utf-8")
        elif path.startswith("/static/") and path[len("/static/") :] in STATIC_TYPES:
            name = path[len("/static/") :]
            self._send(200, site.assets.static[name], STATIC_TYPES[name])
        elif path == "/api/content":
            since = parse_version(query["since"][0]) if "since" in query else None
            self._send_json(site.board.wait_screen(since, site.poll_timeout_s), 200)
        elif path.startswith("/media/"):
            self._send_media(path[len("/media/") :])
        elif path == "/favicon.ico":
            self._send(204, b"", "image/x-icon")
        else:
            raise BadRequest(f"no such page: {path!r:.80}", 404)

    def _send_media(self, rel: str) -> None:
        target = resolve_media(self.server.site.media_root, rel)
        if target is None or rel.startswith("/"):
            raise BadRequest(f"no such media file: {rel!r:.80}", 404)
        try:
            f = target.open("rb")
        except OSError:
            raise BadRequest(f"no such media file: {rel!r:.80}", 404) from None
        with f:
            size = f.seek(0, io.SEEK_END)
            start, end, status = 0, size - 1, 200
            header = self.headers.get("Range")
            if header is not None and size > 0:
                start, end = parse_range(header, size)
                status = 206
            length = max(0, end - start + 1)
            self.send_response(status)
            self.send_header("Content-Type", mimetypes.guess_type(target.name)[0] or "application/octet-stream")
            self.send_header("Content-Length", str(length))
            self.send_header("Accept-Ranges", "bytes")
            if status == 206:
                self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
            self._security_headers("no-cache")
            self.end_headers()
            if self.command == "HEAD":
                return
            f.seek(start)
            left = length
            while left > 0:
                chunk = f.read(min(_CHUNK, left))
                if not chunk:
                    break
                self.wfile.write(chunk)
                left -= len(chunk)

    # -- POST ----------------------------------------------------------------------------------
    def _post(self, path: str, query: dict[str, list[str]]) -> None:
        board = self.server.site.board
        if path not in ("/api/choice", "/api/touch"):
            raise BadRequest(f"no such endpoint: POST {path!r:.80}", 404)
        length = parse_content_length(self.headers.get("Content-Length"), MAX_BODY_BYTES)
        raw = self.rfile.read(length)
        if len(raw) < length:
            raise BadRequest(f"body truncated: {len(raw)} of {length} bytes")
        if path == "/api/choice":
            event = board.accept_choice(parse_choice(raw))
        else:
            event = board.accept_touch(parse_touch(raw))
        self._send_json({"ok": True, "kind": str(event.kind), "content_id": event.content_id}, 200)

    # -- responses -----------------------------------------------------------------------------
    def _send_json(self, obj: dict[str, Any], status: int) -> None:
        self._send(status, json.dumps(obj, ensure_ascii=False).encode("utf-8"), "application/json; charset=utf-8")

    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self._security_headers("no-store")
        self.end_headers()
        if self.command != "HEAD" and status != 204:
            self.wfile.write(body)

    def _security_headers(self, cache: str) -> None:
        self.send_header("Cache-Control", cache)
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        self.send_header("X-Frame-Options", "DENY")
        self.send_header("Content-Security-Policy", CSP)
