"""The process's telemetry stream on Zenoh, under the robot's prefix.

:mod:`mini_hw.telemetry` is in-process: the devices and the DMS publish on named topics, and sinks
in the same process listen. This bridge is one more sink: it puts each JSON message of the chosen
topics on Zenoh, so a dashboard, ``mini fleet`` or any Zenoh client sees them:

- ``mini serve`` forwards the served devices' topics (``/servos/state``, ``/leds/state``...) to
  ``mini/<robot>/telemetry/<topic>`` (e.g. ``mini/R/telemetry/servos/state``);
- a process that drives a remote robot (``driver = "zenoh"``, e.g. ``mini dms run`` on a
  workstation) forwards the DMS's topics: ``/dms/state`` to ``mini/<robot>/dms/state`` (the key the
  robot keeps for ``mini fleet``) and every ``/dms/...`` and ``/perception/...`` topic to
  ``mini/<robot>/telemetry/<topic>``.

Payloads are ``{"t": clock seconds, "message": {...}}`` (``dms/state``: the message itself, which
carries ``t_s``). Image topics are not forwarded (camera frames have their own rate-limited
publication). A message that cannot be encoded is counted and dropped; the bridge never raises
into the publisher (the telemetry bus guarantees that too).
"""

from __future__ import annotations

import contextlib
import logging
import threading
from collections.abc import Callable, Mapping
from typing import Any

import zenoh

from drivers.zenoh import keys
from drivers.zenoh.codec import encode
from mini_hw import telemetry

log = logging.getLogger(__name__)

DMS_TOPICS = {"/dms/state": "json", "/dms/q_update": "json", "/perception/detections": "annotations"}
"""The DMS's topics a driving process forwards (created here if the DMS has not declared them yet,
so the bridge does not depend on import order)."""


def telemetry_key(robot: str, topic: str) -> str:
    """``mini/<robot>/telemetry/<topic without its leading slash>``."""
    return f"{keys.robot_key(robot)}/telemetry/{topic.strip('/')}"


class TelemetryBridge:
    """Forwards the messages of ``topics`` (name -> kind; None: every non-image topic declared now) to Zenoh."""

    def __init__(self, session: zenoh.Session, robot: str, topics: Mapping[str, str] | None = None) -> None:
        self.session = session
        self.robot = robot
        self._topics = None if topics is None else dict(topics)
        self._subscription: telemetry.Subscription | None = None
        self.sent = 0
        self.dropped = 0

    def start(self) -> None:
        if self._topics is not None:
            for name, kind in self._topics.items():
                telemetry.topic(name, kind)  # the same object the DMS gets when it declares it
            names = list(self._topics)
        else:
            names = [t.name for t in telemetry.topics() if t.kind != "image"]
        self._subscription = telemetry.subscribe(self._forward, names)

    def stop(self) -> None:
        if self._subscription is not None:
            self._subscription.close()
            self._subscription = None

    def _forward(self, topic: telemetry.Topic, t: float, message: Any) -> None:
        if topic.kind == "image":
            return
        try:
            if topic.name == "/dms/state":
                self.session.put(keys.dms_state_key(self.robot), encode(message))
            self.session.put(telemetry_key(self.robot, topic.name), encode({"t": t, "message": message}))
            self.sent += 1
        except (TypeError, ValueError, zenoh.ZError) as exc:
            self.dropped += 1
            if self.dropped == 1:
                log.warning("telemetry of %s not forwarded to Zenoh: %s (further drops only counted)", topic.name, exc)


class SharedBridges:
    """One DMS-topics bridge per robot per process, however many devices of it are remote.

    Each remote device has its own link; the first to open starts the robot's bridge on a session of
    its own (made by ``open_session``), the last to close stops it. Telemetry is process-wide, so
    this bookkeeping is too (one instance, :data:`SHARED`).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._bridges: dict[str, tuple[TelemetryBridge, int]] = {}

    def acquire(self, robot: str, open_session: Callable[[], zenoh.Session]) -> None:
        with self._lock:
            if robot in self._bridges:
                bridge, users = self._bridges[robot]
                self._bridges[robot] = (bridge, users + 1)
                return
            bridge = TelemetryBridge(open_session(), robot, DMS_TOPICS)
            bridge.start()
            self._bridges[robot] = (bridge, 1)

    def release(self, robot: str) -> None:
        with self._lock:
            if robot not in self._bridges:
                return
            bridge, users = self._bridges[robot]
            if users > 1:
                self._bridges[robot] = (bridge, users - 1)
                return
            del self._bridges[robot]
        bridge.stop()
        with contextlib.suppress(zenoh.ZError):
            bridge.session.close()


SHARED = SharedBridges()
