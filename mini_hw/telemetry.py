"""One telemetry stream for the whole process: named topics that anything may publish to and
anything may listen to.

The devices (their interfaces' public methods, after the driver's hook succeeded) and the decision
loop publish what they did on a :class:`Topic` (``/servos/state``, ``/dms/state``...). They do not
know who listens: a sink (the Foxglove live view, an MCAP recorder, the terminal view) subscribes
to the topics it wants. When nobody listens, publishing costs one attribute test, because every
publisher first checks :attr:`Topic.subscribed` before building its message::

    SERVOS = telemetry.topic("/servos/state")
    ...
    if SERVOS.subscribed:
        SERVOS.publish(self.clock.now(), {"goal_deg": targets})

Messages are JSON-able dicts, except on image topics (``kind = "image"``), whose message is the
:class:`~mini_hw.devices.camera.RGBDFrame` itself: converting a frame is the sink's work, done only
for the frames it keeps. Times are the injected clock's seconds. A subscriber that raises never
breaks the publisher: its error is counted in :attr:`Topic.errors` and logged once.

This is a small hand-written bus on purpose: it is in-process and synchronous, so a simulation
records exactly what it did at its simulated times with no thread or queue; the transport to
tools (Foxglove's WebSocket protocol, MCAP files) is the Foxglove SDK's (``dms.telemetry``).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable
from typing import Any

log = logging.getLogger(__name__)

Subscriber = Callable[["Topic", float, Any], None]
"""``callback(topic, t, message)``: called in the publisher's thread, must be quick."""

KINDS = ("json", "image", "annotations")
"""What a topic carries: a JSON-able dict, an :class:`RGBDFrame`, or detector boxes (a dict)."""


class Topic:
    """A named stream of messages of one kind."""

    __slots__ = ("name", "kind", "description", "subscribed", "errors", "_subscribers")

    def __init__(self, name: str, kind: str = "json", description: str = "") -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown topic kind {kind!r} (known: {', '.join(KINDS)})")
        self.name = name
        self.kind = kind
        self.description = description
        self.subscribed = False
        """True while at least one subscriber listens: publishers test it before building a message."""
        self.errors = 0
        self._subscribers: tuple[Subscriber, ...] = ()

    def publish(self, t: float, message: Any) -> None:
        """Hand ``message`` (at clock time ``t``) to every subscriber, in subscription order."""
        for subscriber in self._subscribers:
            try:
                subscriber(self, t, message)
            except Exception:  # a broken listener must never break the robot
                self.errors += 1
                if self.errors == 1:
                    log.exception("telemetry subscriber of %s failed (further failures are only counted)", self.name)

    def _add(self, subscriber: Subscriber) -> None:
        self._subscribers = (*self._subscribers, subscriber)
        self.subscribed = True

    def _remove(self, subscriber: Subscriber) -> None:
        self._subscribers = tuple(s for s in self._subscribers if s is not subscriber)
        self.subscribed = bool(self._subscribers)

    def __repr__(self) -> str:
        return f"<Topic {self.name} {self.kind} subscribers={len(self._subscribers)}>"


_topics: dict[str, Topic] = {}
_lock = threading.Lock()


def topic(name: str, kind: str = "json", description: str = "") -> Topic:
    """The topic called ``name``, created on first use (the same object for every caller)."""
    with _lock:
        existing = _topics.get(name)
        if existing is not None:
            if existing.kind != kind:
                raise ValueError(f"topic {name} is a {existing.kind!r} topic, not {kind!r}")
            return existing
        created = Topic(name, kind, description)
        _topics[name] = created
        return created


def topics() -> list[Topic]:
    """Every topic created so far, by name."""
    with _lock:
        return [_topics[n] for n in sorted(_topics)]


class Subscription:
    """What :func:`subscribe` returns: :meth:`close` it (or use ``with``) to stop listening."""

    def __init__(self, subscriber: Subscriber, chosen: list[Topic]) -> None:
        self.subscriber = subscriber
        self.topics = chosen
        self._closed = False

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        with _lock:
            for t in self.topics:
                t._remove(self.subscriber)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def subscribe(subscriber: Subscriber, names: Iterable[str] | None = None) -> Subscription:
    """Call ``subscriber`` for every message on the topics ``names`` (None: every topic that exists
    now; import the publishing modules first, see :func:`dms.telemetry.topics.declare_all`)."""
    with _lock:
        if names is None:
            chosen = list(_topics.values())
        else:
            chosen = []
            for name in names:
                if name not in _topics:
                    raise ValueError(f"no telemetry topic {name!r} (known: {', '.join(sorted(_topics))})")
                chosen.append(_topics[name])
        for t in chosen:
            t._add(subscriber)
    return Subscription(subscriber, chosen)


# -- the devices' topics (the HAL's own; the DMS declares its topics in dms.telemetry.topics) ------
SERVOS = topic("/servos/state", description="servo goals (goal_deg, speed_dps), positions read, torque")
EYES = topic("/eyes/expression", description="the expression shown on each eye")
LEDS = topic("/leds/state", description="every LED after each change")
TABLET_SCREEN = topic("/tablet/screen", description="what the tablet shows (content id, kind, fields)")
TABLET_EVENT = topic("/tablet/event", description="taps and choices on the tablet")
SPEAKER = topic("/speaker/utterance", description="texts said, sounds played, stops")
TOUCH = topic("/touch/event", description="touch and release events as the loop polled them")
VOICE = topic("/voice/segment", description="speech started / ended events as the loop polled them")
CAMERA = topic("/camera/frame", "image", "each RGB-D frame read (sinks write /camera/color, /camera/depth...)")
