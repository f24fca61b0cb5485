"""The tablet's shared state: what the page must show, and what the user did on it.

The device (:mod:`drivers.tablet.web`) writes screens; the HTTP server's handler threads
(:mod:`drivers.tablet.server`) read them, wait for new ones and deliver choices and touches. The
board is the whole boundary between the two: a lock, public methods, nothing else shared.
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from typing import Any

from drivers.tablet.http_fields import BadRequest
from drivers.tablet.schema import ChoiceRequest, TouchRequest
from mini_hw.clock import Clock
from mini_hw.devices.tablet import MenuContent, QuestionContent, TabletContent, TabletEvent, TabletEventKind
from mini_hw.events import EventQueue

log = logging.getLogger(__name__)

KNOWN_SCREENS = 64
"""How many past screens a late choice or touch may still refer to."""
MAX_TRACKED_CLIENTS = 256
"""Pages remembered for the health detail (a flood of made-up client ids cannot grow memory)."""


class ScreenBoard:
    """Current screen, recent screens, the events queue and the request counters, thread-safe."""

    def __init__(self, name: str, clock: Clock, title: str, connected_timeout_s: float) -> None:
        self.name = name
        self.clock = clock
        self.title = title
        self.connected_timeout_s = connected_timeout_s
        self._cond = threading.Condition()
        self._version = 0
        self._screen: dict[str, Any] = {}
        self._known: OrderedDict[int, TabletContent] = OrderedDict()
        self.events: EventQueue[TabletEvent] = EventQueue()
        self._closing = False
        self._active = 0
        self._last_seen: float | None = None
        self._clients: OrderedDict[str, float] = OrderedDict()
        self._rejected = 0
        self._last_rejection = ""
        self._handler_errors = 0
        self._last_handler_error = ""

    # -- the device's side ---------------------------------------------------------------------
    def reset(self, content_id: int) -> None:
        """A new session (open): blank screen, counters and pages forgotten, events dropped."""
        with self._cond:
            self._closing = False
            self._rejected = 0
            self._last_rejection = ""
            self._handler_errors = 0
            self._last_handler_error = ""
            self._clients.clear()
            self._last_seen = None
            # _active is not reset: a request of the previous session may still be ending.
        self.events.drain()
        self.publish({"content_id": content_id, "kind": "blank"})

    def close(self) -> None:
        """Wake every waiting long-poll (the server is going away)."""
        with self._cond:
            self._closing = True
            self._version += 1
            self._cond.notify_all()

    def publish(self, screen: dict[str, Any], content: TabletContent | None = None) -> None:
        """Show ``screen`` (its ``content`` is remembered so that choices on it can be checked)."""
        with self._cond:
            self._version += 1
            self._screen = {**screen, "version": self._version, "title": self.title}
            if content is not None:
                self._known[int(screen["content_id"])] = content
                while len(self._known) > KNOWN_SCREENS:
                    self._known.popitem(last=False)
            self._cond.notify_all()

    @property
    def version(self) -> int:
        with self._cond:
            return self._version

    @property
    def active_requests(self) -> int:
        with self._cond:
            return self._active

    def counters(self) -> tuple[int, str, int, str]:
        """(refused requests, the last refusal, handler errors, the last handler error)."""
        with self._cond:
            return self._rejected, self._last_rejection, self._handler_errors, self._last_handler_error

    def connection(self) -> tuple[bool, int, float | None]:
        """(a browser is connected now, pages seen lately, seconds since the last request)."""
        with self._cond:
            now = self.clock.now()
            ago = None if self._last_seen is None else now - self._last_seen
            connected = self._active > 0 or (ago is not None and ago <= self.connected_timeout_s)
            return connected, len(self._clients), ago

    # -- the server's side ---------------------------------------------------------------------
    def request_started(self, client: str | None) -> None:
        self._seen(client, +1)

    def request_finished(self, client: str | None) -> None:
        self._seen(client, -1)

    def _seen(self, client: str | None, delta: int) -> None:
        with self._cond:
            now = self.clock.now()
            self._last_seen = now
            self._active += delta
            if client:
                self._clients[client] = now
                self._clients.move_to_end(client)
            horizon = now - self.connected_timeout_s
            while self._clients and (
                next(iter(self._clients.values())) < horizon or len(self._clients) > MAX_TRACKED_CLIENTS
            ):
                self._clients.popitem(last=False)

    def reject(self, message: str) -> None:
        """Count a refused request (bad bytes from a client: never a fault of the robot)."""
        with self._cond:
            self._rejected += 1
            self._last_rejection = message
        log.info("%s: refused a request: %s", self.name, message)

    def handler_error(self, exc: BaseException) -> None:
        """Count a bug of the request handler (answered 503; the robot's devices are unaffected)."""
        with self._cond:
            self._handler_errors += 1
            self._last_handler_error = repr(exc)[:200]
        log.error("%s: the request handler failed", self.name, exc_info=exc)

    def wait_screen(self, since: int | None, timeout_s: float) -> dict[str, Any]:
        """The current screen; if it is version ``since``, wait up to ``timeout_s`` for a new one."""
        with self._cond:
            if since is not None:
                self._cond.wait_for(lambda: self._version != since or self._closing, timeout_s)
            return dict(self._screen)

    def accept_choice(self, request: ChoiceRequest) -> TabletEvent:
        """The event of a choice on a recent menu or question; :class:`BadRequest` otherwise."""
        cid, choice = request.content_id, request.choice
        with self._cond:
            content = self._known.get(cid)
            if content is None:
                raise BadRequest(f"unknown content_id {cid} (not one of the last screens shown)")
            if not isinstance(content, MenuContent | QuestionContent):
                raise BadRequest(f"content {cid} is a {type(content).__name__}, it has no options to choose")
            if not 0 <= choice < len(content.options):
                raise BadRequest(f"choice {choice} is out of range: content {cid} has {len(content.options)} options")
            event = TabletEvent(
                TabletEventKind.CHOICE, self.clock.now(), cid, choice=choice, choice_text=content.options[choice]
            )
        self.events.put(event)
        return event

    def accept_touch(self, request: TouchRequest) -> TabletEvent:
        """The event of a touch on a recent screen (or the current blank one)."""
        cid = request.content_id
        with self._cond:
            if cid not in self._known and cid != self._screen.get("content_id"):
                raise BadRequest(f"unknown content_id {cid} (not one of the last screens shown)")
            event = TabletEvent(TabletEventKind.TOUCH, self.clock.now(), cid, x=request.x, y=request.y)
        self.events.put(event)
        return event
