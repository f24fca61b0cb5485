"""``mini serve``'s engine: every device of an open :class:`~mini_hw.robot.Robot` on Zenoh.

Commands are queryables (one per device, ``mini/<robot>/<device>/call/*``, see
:mod:`drivers.zenoh.handlers`); events, servo positions, camera frames, health and faults are
publications; the liveliness token ``mini/<robot>`` is declared last, so a client that sees it
finds everything ready. Calls on one device are serialised by a per-device lock (devices are not
required to be thread-safe). Whatever arrives is checked (:mod:`drivers.zenoh.codec`): a bad
request gets one error reply and the server goes on.

Only clients that present the robot's secret get in (:mod:`mini_hw.zenoh_session.secret`), and a
watchdog (:mod:`drivers.zenoh.watchdog`) makes the robot safe when its last driving client is gone.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import zenoh

from drivers.zenoh import keys
from drivers.zenoh.codec import (
    MAX_PAYLOAD,
    Args,
    WireError,
    decode_object,
    encode,
    error_to_wire,
    event_to_wire,
)
from drivers.zenoh.frames import encode_frame
from drivers.zenoh.handlers import commands_for
from drivers.zenoh.telemetry_bridge import TelemetryBridge
from drivers.zenoh.watchdog import ClientWatchdog
from mini_hw.device import Device
from mini_hw.devices import Tablet, TouchSensors, VoiceActivity
from mini_hw.errors import DeviceOperationError, HalError
from mini_hw.robot import Robot
from mini_hw.safe_state import make_safe
from mini_hw.zenoh_session.endpoints import DEFAULT_ENDPOINT
from mini_hw.zenoh_session.secret import check_secret, new_secret
from mini_hw.zenoh_session.session import open_session, priority, zenoh_config

log = logging.getLogger(__name__)
EVENT_DEVICES = (TouchSensors, VoiceActivity, Tablet)
MAX_STATE_BYTES = 64 * 1024
"""Largest DMS state kept for ``status`` (a real one is a few hundred bytes)."""
MAX_RX_MESSAGE_BYTES = MAX_PAYLOAD + 64 * 1024
"""Largest message the server's Zenoh session reassembles (a request plus its key and attachment);
Zenoh's own default is 1 GiB."""


@dataclass(frozen=True)
class ServeOptions:
    """How a robot is served (the options of ``mini serve``)."""

    robot: str
    listen: str = DEFAULT_ENDPOINT
    zenoh_config: str | None = None
    camera_fps: float = 15.0
    """Frames published per second at most (the camera's own rate caps it)."""
    camera_encoding: Literal["raw", "jpeg"] = "jpeg"
    jpeg_quality: int = 85
    event_period_s: float = 0.002
    """How often input devices are polled for events (touch-to-event latency is about half of it)."""
    state_period_s: float = 0.05
    health_period_s: float = 1.0
    secret: str = field(default_factory=new_secret, repr=False)
    """What a client must present to get in (Zenoh usrpwd); random unless given."""
    rest_timeout_s: float = 5.0
    """How long the watchdog lets the servos travel to the rest pose before torque goes off anyway."""

    def __post_init__(self) -> None:
        keys.check_robot_name(self.robot)
        check_secret(self.secret)
        if not 0 <= self.rest_timeout_s <= 60:
            raise ValueError(f"rest timeout must be in [0, 60] s, got {self.rest_timeout_s}")
        if not 0 < self.camera_fps <= 120:
            raise ValueError(f"camera fps must be in (0, 120], got {self.camera_fps}")
        if not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"JPEG quality must be in 1-100, got {self.jpeg_quality}")
        for name in ("event_period_s", "state_period_s", "health_period_s"):
            if not 0.0005 <= getattr(self, name) <= 60:
                raise ValueError(f"{name} must be in [0.0005, 60] s, got {getattr(self, name)}")


class RobotServer:
    """Serves ``robot`` (already open) until :meth:`stop`; does not close the robot."""

    def __init__(self, robot: Robot, options: ServeOptions) -> None:
        self.robot = robot
        self.options = options
        self.session: zenoh.Session | None = None
        self._locks = {kind: threading.RLock() for kind in robot.devices}
        self._seq = dict.fromkeys(robot.devices, 0)
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._declared: list[Any] = []
        self._threads: list[threading.Thread] = []
        self._stop = threading.Event()
        self._dms_state: Any = None
        self._dms_state_sub: Any = None
        self._bridge: TelemetryBridge | None = None
        self._started_at = robot.clock.now()
        self._last_frame_at: float | None = None
        self._failing_until: dict[str, float] = {}
        """Input devices whose polling failed: not polled again before this clock time."""
        self.watchdog = ClientWatchdog(options.robot, self._make_safe)

    # -- lifecycle -------------------------------------------------------------------------------
    def connect(self) -> None:
        """Open the Zenoh session (listen): a port in use fails here, before the robot is opened."""
        if self.session is None:
            o = self.options
            # the robot presents the secret too, to the Zenoh routers its config connects it to
            config = zenoh_config(listen=[o.listen], config_file=o.zenoh_config, secret=o.secret,
                                  max_message_bytes=MAX_RX_MESSAGE_BYTES)  # fmt: skip
            self.session = open_session(config, "serve", require_secret=o.secret)

    def start(self) -> None:
        o = self.options
        self.connect()
        s = self.session
        assert s is not None
        r = o.robot
        try:
            self._declared.append(self.watchdog.declare(s))
            for kind in self.robot.devices:
                self._declared.append(s.declare_queryable(keys.call_key(r, kind, "*"), self._call_handler(kind)))
                for topic in ("events", "state", "health", "faults", "frame"):
                    key = keys.topic_key(r, kind, topic)
                    # camera frames (~3 MB each) in the low-priority queue: never an event dropped behind them
                    self._publishers[key] = s.declare_publisher(key, express=topic in ("events", "frame"),
                                                                priority=priority(bulk=topic == "frame"))  # fmt: skip
            self._declared.append(s.declare_queryable(keys.status_key(r), self._on_status))
            self._declared.append(s.declare_queryable(keys.clock_key(r), self._on_clock))
            # only the latest DMS state is kept, in Zenoh's ring (a flood of big puts holds one)
            self._dms_state_sub = s.declare_subscriber(keys.dms_state_key(r), zenoh.handlers.RingChannel(1))
            self._declared.append(self._dms_state_sub)
            self._declared.append(s.declare_queryable(keys.bye_key(r), self._on_bye))
            self._spawn("events", self._pump_events, o.event_period_s)
            self._spawn("state", self._publish_servo_state, o.state_period_s)
            self._spawn("health", self._publish_health, o.health_period_s)
            if "camera" in self.robot.devices:
                self._spawn("camera", self._publish_frame, 0.0)
            self._bridge = TelemetryBridge(s, r)
            self._bridge.start()
            self._declared.append(s.liveliness().declare_token(keys.robot_key(r)))
        except BaseException:
            self.stop()
            raise

    def stop(self) -> None:
        """Withdraw the liveliness token first (clients see the robot go), then everything else."""
        self._stop.set()
        if self._bridge is not None:
            self._bridge.stop()
            self._bridge = None
        for entity in reversed(self._declared):
            with contextlib.suppress(zenoh.ZError):
                entity.undeclare()
        self._declared.clear()
        for thread in self._threads:
            thread.join(timeout=3.0)
        self._threads.clear()
        self.watchdog.join(timeout=self.options.rest_timeout_s + 3.0)
        for publisher in self._publishers.values():
            with contextlib.suppress(zenoh.ZError):
                publisher.undeclare()
        self._publishers.clear()
        if self.session is not None:
            self.session.close()
            self.session = None

    def __enter__(self) -> RobotServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _spawn(self, name: str, step: Callable[[], None], period: float) -> None:
        def loop() -> None:
            while not self._stop.is_set():
                try:
                    step()
                except HalError as exc:  # e.g. the camera timed out: said once a second at most
                    log.warning("serve: %s: %s", name, exc)
                    self._stop.wait(1.0)
                except Exception:  # a failing publisher must not stop serving the commands
                    log.exception("serve: %s publisher failed", name)
                    self._stop.wait(1.0)
                if period:
                    self._stop.wait(period)

        thread = threading.Thread(target=loop, name=f"mini-serve-{name}", daemon=True)
        thread.start()
        self._threads.append(thread)

    def _put(self, kind: str, topic: str, payload: bytes, *, only_if_matched: bool = False) -> bool:
        publisher = self._publishers.get(keys.topic_key(self.options.robot, kind, topic))
        if publisher is None or (only_if_matched and not _watched(publisher)):
            return False
        publisher.put(payload)
        return True

    # -- commands --------------------------------------------------------------------------------
    def _call_handler(self, kind: str) -> Callable[[zenoh.Query], None]:
        device = self.robot.devices[kind]
        table = commands_for(device)
        lock = self._locks[kind]

        def extra(name: str) -> Callable[[Device, Args], Any] | None:
            if name == "health":
                return lambda d, a: self._device_health(kind, d)
            if name == "flush" and isinstance(device, EVENT_DEVICES):
                return lambda d, a: self._flush(kind)
            return None

        def on_query(query: zenoh.Query) -> None:
            method = str(query.key_expr).rsplit("/", 1)[-1]
            try:
                handler = table.get(method) or extra(method)
                if handler is None:
                    known = ", ".join([*table, "health"] + (["flush"] if isinstance(device, EVENT_DEVICES) else []))
                    raise WireError(kind, f"unknown method {method!r} (known: {known})")
                payload = query.payload.to_bytes() if query.payload is not None else None
                args = Args(decode_object(payload, kind, "request"), kind)
                self.watchdog.commanded(kind, method, query.attachment)
                with lock:
                    if kind == "servos" and method in ("move", "move_plan"):
                        self._resume_servos()
                    result = handler(device, args)
                reply = encode({"result": result})
            except Exception as exc:  # every failure is one error reply, never a dead queryable
                if not isinstance(exc, HalError):
                    log.warning("serve: %s.%s failed: %r", kind, method, exc)
                query.reply_err(encode(error_to_wire(exc)))
                return
            query.reply(query.key_expr, reply)

        return on_query

    def _on_status(self, query: zenoh.Query) -> None:
        devices = {}
        for kind, device in self.robot.devices.items():
            with self._locks[kind]:
                health = self._device_health(kind, device)
            devices[kind] = {"driver": type(device).__name__, **health}
        status = {
            "robot": self.options.robot,
            "uptime_s": self.robot.clock.now() - self._started_at,
            "devices": devices,
            "dms": self._latest_dms_state(),
            "watchdog": self.watchdog.status(),
        }
        query.reply(query.key_expr, encode({"result": status}))

    # -- the watchdog's safe state ---------------------------------------------------------------
    def _make_safe(self, reason: str) -> None:
        """The robot's one safe state, holding each device's lock; the robot stays open."""
        report = make_safe(self.robot.devices, locks=self._locks, rest_timeout_s=self.options.rest_timeout_s)
        self.watchdog.servos_released = any(step == "torque off" for step, _ in report.steps)
        log.warning("serve: robot made safe (%s): %s", reason, report.summary())

    def _resume_servos(self) -> None:
        """After the watchdog released the servos, a client's next move gets torque back first."""
        if self.watchdog.servos_released:
            self.robot.servos.set_torque(True)
            self.watchdog.servos_released = False
            log.info("serve: servo torque back on for a returning client's move")

    def _device_health(self, kind: str, device: Device) -> dict[str, Any]:
        health = _health(device)
        if kind == "servos" and self.watchdog.servos_released:
            health["detail"] = (f"{health['detail']}; " if health["detail"] else "") + (
                f"torque off by the watchdog ({self.watchdog.last_reason}); the next move turns it on"
            )
        return health

    def _on_bye(self, query: zenoh.Query) -> None:
        """A client closing normally: its outputs stay as it set them (see :mod:`drivers.zenoh.watchdog`)."""
        query.reply(query.key_expr, encode({"result": self.watchdog.leaving(query.attachment)}))

    def _on_clock(self, query: zenoh.Query) -> None:
        query.reply(query.key_expr, encode({"result": self.robot.clock.now()}))

    def _latest_dms_state(self) -> Any:
        """The last DMS state published for this robot (a JSON object), for ``status``."""
        sub, sample = self._dms_state_sub, None
        while sub is not None and (newer := sub.try_recv()) is not None:
            sample = newer
        if sample is not None:
            try:
                self._dms_state = decode_object(sample.payload.to_bytes(), "dms", "DMS state", MAX_STATE_BYTES)
            except WireError as exc:
                log.warning("serve: ignored a DMS state: %s", exc)
        return self._dms_state

    # -- publications ----------------------------------------------------------------------------
    def _flush(self, kind: str) -> int:
        """Publish the device's pending events now; return the sequence number of the last one."""
        device = self.robot.devices[kind]
        with self._locks[kind]:
            events = device.poll_events()  # type: ignore[attr-defined]
            for event in events:
                self._seq[kind] += 1
                self._put(kind, "events", encode({"seq": self._seq[kind], **event_to_wire(event)}))
            return self._seq[kind]

    def _pump_events(self) -> None:
        """Poll every input device; one that fails is said once on ``faults`` and retried at the
        health period, without holding up the others' events."""
        now = self.robot.clock.now()
        for kind, device in self.robot.devices.items():
            if not isinstance(device, EVENT_DEVICES) or now < self._failing_until.get(kind, now):
                continue
            try:
                self._flush(kind)
            except HalError as exc:
                if kind not in self._failing_until:
                    self._put_fault(kind, now, exc)
                self._failing_until[kind] = now + self.options.health_period_s
                continue
            if self._failing_until.pop(kind, None) is not None:
                self._put_fault(kind, now, None)

    def _put_fault(self, kind: str, timestamp: float, error: BaseException | None) -> None:
        wire = error_to_wire(error) if error is not None else None
        message = {"device": kind, "timestamp": timestamp, "recovered": error is None, "error": wire}
        self._put(kind, "faults", encode(message))

    def _publish_servo_state(self) -> None:
        servos = self.robot.devices.get("servos")
        publisher = self._publishers.get(keys.topic_key(self.options.robot, "servos", "state"))
        if servos is None or publisher is None or not _watched(publisher):
            return
        with self._locks["servos"]:
            positions = self.robot.servos.positions()
            moving = self.robot.servos.is_moving()
        publisher.put(encode({"timestamp": self.robot.clock.now(), "positions": positions, "moving": moving}))

    def _publish_health(self) -> None:
        now = self.robot.clock.now()
        for kind, device in self.robot.devices.items():
            with self._locks[kind]:
                health = self._device_health(kind, device)
            self._put(kind, "health", encode({"timestamp": now, **health}))
        for fault in self.robot.poll_faults():
            error = fault.error if fault.error is not None or fault.recovered else DeviceOperationError(
                fault.device, "fault"
            )
            self._put_fault(fault.device, fault.timestamp, None if fault.recovered else error)

    def _publish_frame(self) -> None:
        """Read frames at the camera's pace; publish at most ``camera_fps`` of them, only when watched."""
        publisher = self._publishers.get(keys.topic_key(self.options.robot, "camera", "frame"))
        if publisher is None or not _watched(publisher):
            self._stop.wait(0.05)
            return
        o = self.options
        with self._locks["camera"]:
            frame = self.robot.camera.read(timeout=1.0)
        last = self._last_frame_at
        if last is not None and frame.timestamp - last < 1.0 / o.camera_fps - 1e-3:
            return
        self._last_frame_at = frame.timestamp
        publisher.put(encode_frame(frame, o.camera_encoding, o.jpeg_quality))


def _watched(publisher: zenoh.Publisher) -> bool:
    """Whether anyone subscribes to ``publisher`` (nothing is read or encoded for nobody)."""
    status: Any = publisher.matching_status
    return bool(getattr(status, "matching", status))


def _health(device: Device) -> dict[str, Any]:
    try:
        h = device.health()
        return {"ok": h.ok, "detail": h.detail}
    except HalError as exc:
        return {"ok": False, "detail": str(exc)}
