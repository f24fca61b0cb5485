"""Tablet driver ``"web"``: the tablet is a web page that the physical tablet's browser shows.

The robot runs a small HTTP server (standard library only: :class:`http.server.ThreadingHTTPServer`
in a :class:`~mini_hw.worker.BackgroundWorker`); the tablet's browser, in kiosk mode, opens
:attr:`WebTablet.url`. The page (``drivers/tablet/static/``: plain HTML, JS and CSS, no build
step, nothing fetched from elsewhere) long-polls ``GET /api/content`` for the current screen and
renders it; the user's taps come back as ``POST /api/choice`` (an option of a menu or question)
and ``POST /api/touch`` (anywhere else, normalised ``x``, ``y`` in [0, 1]), each naming the content
id of the screen they were made on.

Every POST is validated (JSON object with exactly the expected keys and types, a content id the
driver has shown, an option index that exists on that screen, coordinates on the screen). A bad
one is answered with HTTP 400 and a one-line JSON ``{"error": ...}`` message, counted in
:attr:`WebTablet.rejected_requests`, and never raises anywhere; a good one becomes a
:class:`~mini_hw.devices.tablet.TabletEvent` (timestamped with the injected clock when it arrives)
for :meth:`~mini_hw.devices.tablet.Tablet.poll_events`.

Images and videos are files under ``media_dir``; :meth:`show` refuses a path that is missing or
resolves outside it (``..``, absolute paths elsewhere, symlinks out), and the server never serves
anything outside it.

Health (:meth:`WebTablet.health`) is ok when the server thread runs *and* a browser is connected:
a page request is in progress (the page's long-poll is almost always in progress), or one ended
less than ``connected_timeout_s`` ago on the injected clock. A robot whose tablet is off, asleep
or showing another page is therefore unhealthy, with a detail that says so.
"""

from __future__ import annotations

import contextlib
import errno
import html
import http.server
import json
import logging
import math
import mimetypes
import socket
import socketserver
import threading
from collections import OrderedDict
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar
from urllib.parse import parse_qs, quote, unquote, urlsplit

from mini_hw.clock import Clock
from mini_hw.device import DeviceHealth
from mini_hw.devices.tablet import (
    ImageContent,
    MenuContent,
    QuestionContent,
    Tablet,
    TabletContent,
    TabletEvent,
    TabletEventKind,
    TabletInfo,
    TextContent,
    VideoContent,
)
from mini_hw.errors import DeviceClosedError, DeviceInitError, DeviceOperationError, InvalidCommandError
from mini_hw.events import EventQueue
from mini_hw.worker import BackgroundWorker

log = logging.getLogger(__name__)

MAX_BODY_BYTES = 4096
"""Largest POST body accepted (a choice or a touch is well under 200 bytes)."""
KNOWN_SCREENS = 64
"""How many past screens a late choice or touch may still refer to."""
_STATIC_FILES = {"tablet.js": "text/javascript; charset=utf-8", "tablet.css": "text/css; charset=utf-8"}
_CHUNK = 64 * 1024
WEB_TABLET_INFO = TabletInfo()
"""The web tablet's capabilities: the HAL's defaults (formats every browser shows)."""


@dataclass(frozen=True)
class WebTabletParams:
    host: str = "127.0.0.1"
    """Address the server listens on: "127.0.0.1" (this machine only) or "0.0.0.0" (the robot's
    network, so the tablet can reach it)."""
    port: int = 8765
    """TCP port; 0 picks a free one (see :attr:`WebTablet.url`)."""
    media_dir: str = "."
    """Directory images and videos are resolved in and served from; nothing outside it is shown."""
    title: str = "Mini"
    """Title of the page (the browser tab, when not in kiosk mode)."""
    poll_timeout_s: float = 10.0
    """How long the page's long-poll waits for a new screen before it is answered unchanged."""
    connected_timeout_s: float = 5.0
    """A browser counts as connected while a request is in progress or for this long after one."""

    def __post_init__(self) -> None:
        if not self.host:
            raise ValueError("host must not be empty")
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port must be in 0-65535, got {self.port}")
        if not 0 < self.poll_timeout_s <= 300:
            raise ValueError(f"poll_timeout_s must be in (0, 300], got {self.poll_timeout_s}")
        if not self.connected_timeout_s > 0:
            raise ValueError(f"connected_timeout_s must be > 0, got {self.connected_timeout_s}")


class BadRequest(Exception):
    """A request the page (or anyone) sent that the driver refuses; answered with ``status``."""

    def __init__(self, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.status = status


class WebTablet(Tablet):
    """A tablet shown by a browser that opens :attr:`url` (see the module docstring)."""

    Params: ClassVar[type[Any]] = WebTabletParams
    params: WebTabletParams

    def __init__(
        self, params: WebTabletParams | None = None, *, clock: Clock | None = None, name: str | None = None
    ) -> None:
        super().__init__(params, clock=clock, name=name)
        self._cond = threading.Condition()
        self._server: _Server | None = None
        self._worker: BackgroundWorker | None = None
        self._url = ""
        self._version = 0
        self._screen: dict[str, Any] = self._blank_screen()
        self._known: OrderedDict[int, TabletContent] = OrderedDict()
        self._events: EventQueue[TabletEvent] = EventQueue()
        self._closing = False
        self._active_requests = 0
        self._last_seen: float | None = None
        self._clients: dict[str, float] = {}
        self._rejected = 0
        self._last_rejection = ""
        self._index_html = ""
        self._static: dict[str, bytes] = {}

    @property
    def info(self) -> TabletInfo:
        """What a browser shows: images and videos of the usual web formats, up to 8 options."""
        return WEB_TABLET_INFO

    # -- public extras -----------------------------------------------------------------------
    @property
    def url(self) -> str:
        """The page's address, e.g. ``http://127.0.0.1:8765/`` (the real port when ``port = 0``)."""
        if self._server is None:
            raise DeviceClosedError(self.name, "the tablet is not open: no page is served")
        return self._url

    @property
    def media_root(self) -> Path:
        """``media_dir``, resolved."""
        return Path(self.params.media_dir).resolve()

    @property
    def rejected_requests(self) -> int:
        """How many requests were refused (bad JSON, unknown content id, bad index, ...) since open."""
        with self._cond:
            return self._rejected

    @property
    def last_rejection(self) -> str:
        """The message of the last refused request ("" if none)."""
        with self._cond:
            return self._last_rejection

    @property
    def screen_version(self) -> int:
        """Increments with every show, clear and open; the page reports the version it renders
        in ``<body data-version>`` (handy to wait for it in browser tests)."""
        with self._cond:
            return self._version

    @property
    def queued_events(self) -> int:
        """How many events wait for :meth:`poll_events` (does not drain them)."""
        return len(self._events)

    @property
    def requests_in_progress(self) -> int:
        """How many HTTP requests are being handled now (the page's long-poll is one of them)."""
        with self._cond:
            return self._active_requests

    def browser_connected(self) -> bool:
        """Whether a browser is connected now (see the module docstring for what that means)."""
        with self._cond:
            return self._connected_locked()

    # -- lifecycle ---------------------------------------------------------------------------
    def _open(self) -> None:
        media = self.media_root
        if not media.is_dir():
            raise DeviceInitError(self.name, f"media_dir {self.params.media_dir!r} is not a directory ({media})")
        static = resources.files("drivers.tablet") / "static"
        try:
            template = (static / "index.html").read_text(encoding="utf-8")
            self._static = {name: (static / name).read_bytes() for name in _STATIC_FILES}
        except OSError as exc:
            raise DeviceInitError(self.name, f"the page's files are missing from the package: {exc}") from exc
        self._index_html = template.replace("{{TITLE}}", html.escape(self.params.title))
        with self._cond:
            self._closing = False
            self._rejected = 0
            self._last_rejection = ""
            self._clients.clear()
            self._last_seen = None
            # _active_requests is not reset: a request of the previous session may still be ending.
            self._version += 1
            self._screen = self._blank_screen()
        self._current = None
        self._events.drain()
        try:
            server = _Server((self.params.host, self.params.port), _Handler, self)
        except OSError as exc:
            why = "the port is already in use" if exc.errno == errno.EADDRINUSE else str(exc)
            raise DeviceInitError(
                self.name, f"cannot serve the tablet page on {self.params.host}:{self.params.port}: {why}"
            ) from exc
        host, port = server.server_address[:2]
        shown_host = "127.0.0.1" if host in ("0.0.0.0", "") else str(host)
        if ":" in shown_host:
            shown_host = f"[{shown_host}]"
        self._url = f"http://{shown_host}:{port}/"
        self._server = server
        self._worker = BackgroundWorker(
            self.name, self._serve_once, on_error=self._on_worker_error, thread_name=f"{self.name}-http"
        )
        self._worker.start()
        log.info("%s: serving the tablet page at %s (media from %s)", self.name, self._url, media)

    def _close(self) -> None:
        with self._cond:
            self._closing = True
            self._version += 1
            self._cond.notify_all()
        if self._worker is not None:
            self._worker.stop()
            self._worker = None
        if self._server is not None:
            self._server.server_close()
            self._server = None
        self._url = ""

    def _serve_once(self) -> None:
        """The worker's step: accept one connection (handled in its own thread) or time out."""
        server = self._server
        if server is not None:
            server.handle_request()

    def _on_worker_error(self, exc: BaseException) -> None:
        self._report_fault(DeviceOperationError(self.name, f"the tablet's HTTP server stopped: {exc!r}"))

    def _check_worker(self) -> None:
        if self._worker is not None:
            self._worker.raise_if_failed()

    # -- health ------------------------------------------------------------------------------
    def health(self) -> DeviceHealth:
        """Ok when the server runs and a browser is connected (see the module docstring)."""
        if not self.is_open or self._worker is None:
            return DeviceHealth(False, "closed")
        if self._worker.error is not None:
            return DeviceHealth(False, f"the HTTP server stopped: {self._worker.error!r}")
        with self._cond:
            if self._connected_locked():
                n = len(self._clients)
                pages = f" ({n} page{'s' * (n != 1)})" if n else ""
                return DeviceHealth(True, f"browser connected to {self._url}{pages}")
            if self._last_seen is None:
                return DeviceHealth(False, f"no browser has opened {self._url} yet")
            ago = self.clock.now() - self._last_seen
            return DeviceHealth(False, f"no browser connected to {self._url} for {ago:.1f} s")

    def _connected_locked(self) -> bool:
        if self._active_requests > 0:
            return True
        return self._last_seen is not None and self.clock.now() - self._last_seen <= self.params.connected_timeout_s

    # -- the interface -----------------------------------------------------------------------
    def _show(self, content: TabletContent, content_id: int) -> None:
        self._check_worker()
        screen: dict[str, Any] = {"content_id": content_id}
        if isinstance(content, ImageContent):
            screen.update(kind="image", src=self._media_url(content.path, content_id))
        elif isinstance(content, VideoContent):
            screen.update(kind="video", src=self._media_url(content.path, content_id), loop=content.loop)
        elif isinstance(content, TextContent):
            screen.update(kind="text", text=content.text)
        elif isinstance(content, MenuContent):
            screen.update(kind="menu", prompt=content.prompt, options=list(content.options))
        elif isinstance(content, QuestionContent):
            # The right answer stays on the robot: the page has no use for it.
            screen.update(kind="question", question=content.question, options=list(content.options))
        else:
            raise InvalidCommandError(self.name, f"cannot show {content!r}: not a tablet content")
        self._publish(screen, content_id, content)

    def _clear(self) -> None:
        self._check_worker()
        self._publish({"content_id": self.content_id, "kind": "blank"}, None, None)

    def _poll_events(self) -> list[TabletEvent]:
        self._check_worker()
        return self._events.drain()

    def _publish(self, screen: dict[str, Any], content_id: int | None, content: TabletContent | None) -> None:
        with self._cond:
            self._version += 1
            screen["version"] = self._version
            screen["title"] = self.params.title
            self._screen = screen
            if content_id is not None and content is not None:
                self._known[content_id] = content
                while len(self._known) > KNOWN_SCREENS:
                    self._known.popitem(last=False)
            self._cond.notify_all()

    def _blank_screen(self) -> dict[str, Any]:
        return {"version": self._version, "content_id": self.content_id, "kind": "blank", "title": self.params.title}

    def _media_url(self, path: str, content_id: int) -> str:
        root = self.media_root
        p = Path(path)
        resolved = (p if p.is_absolute() else root / p).resolve()
        if not resolved.is_relative_to(root):
            raise InvalidCommandError(self.name, f"media path {path!r} is outside media_dir {str(root)!r}")
        if not resolved.is_file():
            raise InvalidCommandError(self.name, f"media file {path!r} does not exist in media_dir {str(root)!r}")
        return "/media/" + quote(resolved.relative_to(root).as_posix()) + f"?v={content_id}"

    # -- called by the request handler threads -----------------------------------------------
    def _seen(self, client: str | None, start: bool) -> None:
        with self._cond:
            now = self.clock.now()
            self._last_seen = now
            self._active_requests += 1 if start else -1
            if client:
                self._clients[client] = now
            horizon = now - self.params.connected_timeout_s
            for key in [k for k, t in self._clients.items() if t < horizon]:
                del self._clients[key]

    def _reject(self, message: str) -> None:
        with self._cond:
            self._rejected += 1
            self._last_rejection = message
        log.info("%s: refused a request: %s", self.name, message)

    def _wait_screen(self, since: int | None) -> dict[str, Any]:
        """The current screen; if it is version ``since``, wait up to ``poll_timeout_s`` for a new one."""
        with self._cond:
            if since is not None:
                self._cond.wait_for(lambda: self._version != since or self._closing, self.params.poll_timeout_s)
            return dict(self._screen)

    def _accept_choice(self, body: dict[str, Any]) -> TabletEvent:
        _check_keys(body, required={"content_id", "choice"}, optional={"client"})
        content_id = _int_field(body, "content_id")
        choice = _int_field(body, "choice")
        with self._cond:
            content = self._known.get(content_id)
            if content is None:
                raise BadRequest(f"unknown content_id {content_id} (not one of the last screens shown)")
            if not isinstance(content, MenuContent | QuestionContent):
                raise BadRequest(f"content {content_id} is a {type(content).__name__}, it has no options to choose")
            if not 0 <= choice < len(content.options):
                raise BadRequest(
                    f"choice {choice} is out of range: content {content_id} has {len(content.options)} options"
                )
            event = TabletEvent(
                TabletEventKind.CHOICE, self.clock.now(), content_id, choice=choice, choice_text=content.options[choice]
            )
        self._events.put(event)
        return event

    def _accept_touch(self, body: dict[str, Any]) -> TabletEvent:
        _check_keys(body, required={"content_id", "x", "y"}, optional={"client"})
        content_id = _int_field(body, "content_id")
        x = _coord_field(body, "x")
        y = _coord_field(body, "y")
        with self._cond:
            if content_id not in self._known and content_id != self._screen.get("content_id"):
                raise BadRequest(f"unknown content_id {content_id} (not one of the last screens shown)")
            event = TabletEvent(TabletEventKind.TOUCH, self.clock.now(), content_id, x=x, y=y)
        self._events.put(event)
        return event

    def _report_handler_bug(self, exc: BaseException) -> None:
        log.error("%s: the request handler failed", self.name, exc_info=exc)
        self._report_fault(DeviceOperationError(self.name, f"the tablet's request handler failed: {exc!r}"))


def _check_keys(body: dict[str, Any], *, required: set[str], optional: set[str]) -> None:
    missing = sorted(required - body.keys())
    if missing:
        raise BadRequest(f"missing key(s): {', '.join(missing)}")
    unknown = sorted(body.keys() - required - optional)
    if unknown:
        raise BadRequest(f"unknown key(s): {', '.join(unknown)}")
    client = body.get("client")
    if client is not None and not (isinstance(client, str) and len(client) <= 64):
        raise BadRequest("client must be a string of at most 64 characters")


def _int_field(body: dict[str, Any], key: str) -> int:
    value = body[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise BadRequest(f"{key} must be an integer, got {type(value).__name__} {value!r:.40}")
    return value


def _coord_field(body: dict[str, Any], key: str) -> float:
    value = body[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise BadRequest(f"{key} must be a number, got {type(value).__name__} {value!r:.40}")
    x = float(value)
    if not (math.isfinite(x) and 0.0 <= x <= 1.0):
        raise BadRequest(f"{key} must be in [0, 1] (normalised screen coordinate), got {value!r}")
    return x


def _reject_constant(name: str) -> Any:
    raise BadRequest(f"{name} is not a valid JSON number")


def _parse_json_object(raw: bytes) -> dict[str, Any]:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BadRequest(f"body is not UTF-8: {exc.reason} at byte {exc.start}") from None
    try:
        body = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise BadRequest(f"body is not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise BadRequest("body is not valid JSON: nested too deeply") from None
    if not isinstance(body, dict):
        raise BadRequest(f"body must be a JSON object, got {type(body).__name__}")
    return body


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True
    timeout = 0.1  # handle_request() returns after this long without a connection: the worker's step

    def __init__(self, address: tuple[str, int], handler: type[http.server.BaseHTTPRequestHandler], tablet: WebTablet):
        self.tablet = tablet
        if ":" in address[0]:
            self.address_family = socket.AF_INET6
        super().__init__(address, handler)

    def server_bind(self) -> None:
        # HTTPServer.server_bind looks the host name up (socket.getfqdn), which can hang for
        # seconds on a robot without DNS; the name is not needed.
        socketserver.TCPServer.server_bind(self)
        host, port = self.server_address[:2]
        self.server_name = str(host)
        self.server_port = int(port)

    def handle_error(self, request: Any, client_address: Any) -> None:
        import sys

        exc = sys.exc_info()[1]
        if isinstance(exc, ConnectionError | TimeoutError):
            return  # the browser went away mid-request: normal for a tablet
        if exc is not None:
            self.tablet._report_handler_bug(exc)


class _Handler(http.server.BaseHTTPRequestHandler):
    server: _Server
    server_version = "MiniTablet/1"
    sys_version = ""
    timeout = 30  # a client that connects and sends nothing does not hold a thread forever

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        # Only http.server's own checks come here (malformed request line, unknown method, header
        # too long): count them with the driver's refusals.
        if code >= 400:
            self.server.tablet._reject(f"{code} {message or ''} (request {self.requestline!r:.80})".strip())
        super().send_error(code, message, explain)

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        log.debug("%s: %s %s", self.server.tablet.name, self.address_string(), format % args)

    # -- dispatch ----------------------------------------------------------------------------
    def do_GET(self) -> None:
        self._dispatch(self._get)

    def do_HEAD(self) -> None:
        self._dispatch(self._get)

    def do_POST(self) -> None:
        self._dispatch(self._post)

    def _dispatch(self, fn: Any) -> None:
        tablet = self.server.tablet
        url = urlsplit(self.path)
        query = parse_qs(url.query)
        client = query.get("client", [None])[0]
        tablet._seen(client, start=True)
        try:
            fn(url.path, query)
        except BadRequest as exc:
            tablet._reject(f"{self.command} {url.path}: {exc}")
            self._send_json({"error": str(exc)}, exc.status)
        except (ConnectionError, TimeoutError):
            pass
        except Exception as exc:  # noqa: BLE001 - a bug must not kill the server; it becomes a fault
            tablet._report_handler_bug(exc)
            with contextlib.suppress(OSError):
                self._send_json({"error": "internal error (reported as a fault of the tablet)"}, 500)
        finally:
            tablet._seen(client, start=False)

    # -- GET ---------------------------------------------------------------------------------
    def _get(self, path: str, query: dict[str, list[str]]) -> None:
        tablet = self.server.tablet
        if path in ("/", "/index.html"):
            self._send(200, tablet._index_html.encode("utf-8"), "text/html; charset=utf-8")
        elif path.startswith("/static/") and path[len("/static/") :] in _STATIC_FILES:
            name = path[len("/static/") :]
            self._send(200, tablet._static[name], _STATIC_FILES[name])
        elif path == "/api/content":
            since: int | None = None
            if "since" in query:
                raw = query["since"][0]
                if not raw.lstrip("-").isdigit() or len(raw) > 18:
                    raise BadRequest(f"since must be an integer version, got {raw!r:.40}")
                since = int(raw)
            self._send_json(tablet._wait_screen(since), 200)
        elif path.startswith("/media/"):
            self._send_media(path[len("/media/") :])
        elif path == "/favicon.ico":
            self._send(204, b"", "image/x-icon")
        else:
            raise BadRequest(f"no such page: {path!r:.80}", 404)

    def _send_media(self, quoted: str) -> None:
        tablet = self.server.tablet
        rel = unquote(quoted)
        root = tablet.media_root
        if not rel or "\x00" in rel or rel.startswith("/") or "\\" in rel:
            raise BadRequest(f"no such media file: {rel!r:.80}", 404)
        target = (root / rel).resolve()
        if not target.is_relative_to(root) or not target.is_file():
            raise BadRequest(f"no such media file: {rel!r:.80}", 404)
        ctype = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        size = target.stat().st_size
        start, end = 0, size - 1
        status = 200
        header = self.headers.get("Range")
        if header is not None and size > 0:
            start, end = _parse_range(header, size)
            status = 206
        length = max(0, end - start + 1)
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(length))
        self.send_header("Accept-Ranges", "bytes")
        if status == 206:
            self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Cache-Control", "no-cache")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        if self.command == "HEAD":
            return
        with target.open("rb") as f:
            f.seek(start)
            left = length
            while left > 0:
                chunk = f.read(min(_CHUNK, left))
                if not chunk:
                    break
                self.wfile.write(chunk)
                left -= len(chunk)

    # -- POST --------------------------------------------------------------------------------
    def _post(self, path: str, query: dict[str, list[str]]) -> None:
        tablet = self.server.tablet
        if path not in ("/api/choice", "/api/touch"):
            raise BadRequest(f"no such endpoint: POST {path!r:.80}", 404)
        length_header = self.headers.get("Content-Length")
        if length_header is None or not length_header.isdigit():
            raise BadRequest("a Content-Length header is required", 411)
        length = int(length_header)
        if length > MAX_BODY_BYTES:
            raise BadRequest(f"body too large: {length} bytes (at most {MAX_BODY_BYTES})", 413)
        raw = self.rfile.read(length)
        if len(raw) < length:
            raise BadRequest(f"body truncated: {len(raw)} of {length} bytes")
        body = _parse_json_object(raw)
        event = tablet._accept_choice(body) if path == "/api/choice" else tablet._accept_touch(body)
        self._send_json({"ok": True, "kind": str(event.kind), "content_id": event.content_id}, 200)

    # -- responses ---------------------------------------------------------------------------
    def _send_json(self, obj: dict[str, Any], status: int) -> None:
        self._send(status, json.dumps(obj, ensure_ascii=False).encode("utf-8"), "application/json; charset=utf-8")

    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        if ctype.startswith("text/html"):
            self.send_header(
                "Content-Security-Policy",
                "default-src 'self'; img-src 'self'; media-src 'self'; connect-src 'self'; object-src 'none'",
            )
        self.end_headers()
        if self.command != "HEAD" and status != 204:
            self.wfile.write(body)


def _parse_range(header: str, size: int) -> tuple[int, int]:
    """One ``bytes=a-b`` / ``bytes=a-`` / ``bytes=-n`` range, clipped to the file; 416 otherwise."""
    unit, _, spec = header.partition("=")
    if unit.strip() != "bytes" or "," in spec:
        raise BadRequest(f"unsupported Range {header!r:.60} (one byte range only)", 416)
    first, _, last = spec.strip().partition("-")
    try:
        if first == "":
            n = int(last)
            if n <= 0:
                raise ValueError
            return max(0, size - n), size - 1
        start = int(first)
        end = int(last) if last else size - 1
    except ValueError:
        raise BadRequest(f"malformed Range {header!r:.60}", 416) from None
    if start < 0 or start >= size or end < start:
        raise BadRequest(f"Range {header!r:.60} is outside the file ({size} bytes)", 416)
    return start, min(end, size - 1)
