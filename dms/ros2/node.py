"""The robot as one ROS 2 node: what ``mini ros2`` publishes, subscribes to and serves.

:class:`RobotNode` sits on a node of the rmw_zenoh wire layer (:mod:`mini_hw.ros2`) and on an
open robot. Where each message comes from:

- ``/joint_states`` (``sensor_msgs/JointState``) is sampled from the servos at ``joint_rate_hz`` by
  the main thread (:meth:`RobotNode.serve_until`), only while someone subscribes;
- ``/diagnostics`` (every device's health, each ``diagnostics_period_s``), ``/voice/is_speaking``
  and ``/humans/voices/tracked`` are published by the main thread too;
- touches, voice activity and tablet choices are the devices' own telemetry (:mod:`mini_hw.telemetry`:
  the interfaces publish each event as it is polled): with ``--dms`` the decision loop polls them
  at its tick, without it the main thread polls them every ``event_period_s``; either way they go
  out as ``/touch/<pad>``, ``/voice/is_speaking`` and ``/tablet/choice``;
- camera frames are the camera interface's telemetry too (each frame read): with ``--dms`` the
  detector's own reads, without it a camera thread that reads only while an image topic has a
  subscriber; at most ``camera_fps`` of them go out as ``/camera/{color,depth}/image_raw`` and
  ``camera_info``, only while subscribed;
- ROS4HRI (:mod:`dms.ros2.hri`) from the detector's ``/perception/detections`` and the DMS's
  ``/dms/state``, which also goes out as ``mini_msgs/DmsState``.

Commands (``/joint_goals``, ``/eyes/expression``, ``/leds/heart``, ``/leds/cheeks``, ``/say``)
and the services (``/dms/rest``, ``/dms/set_user``) are run by the main thread
(:mod:`dms.ros2.commands`).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from dms.ros2 import hri
from dms.ros2.commands import CommandQueue, Outputs
from dms.ros2.messages import (
    COLOR_FRAME,
    DEPTH_FRAME,
    JointStates,
    boolean,
    camera_info,
    color_image,
    depth_image,
    dms_state,
    string,
)
from dms.ros2.messages import diagnostics as diagnostics_message
from dms.telemetry.topics import DETECTIONS, DMS_STATE
from dms.user_position import UserPosition
from mini_hw import telemetry
from mini_hw.absent import is_absent
from mini_hw.clock import unix_time_ns
from mini_hw.devices.camera import RGBDFrame
from mini_hw.errors import HalError
from mini_hw.robot import Robot
from mini_hw.ros2.cdr import ImageCdr, StampedCdr, stamp_parts

log = logging.getLogger("mini.ros2")

SERVICE_TIMEOUT_S = 5.0
"""How long a service call waits for the main thread (a DMS tick in progress) before failing."""
MAX_USER_ID = 64


@dataclass(frozen=True)
class NodeOptions:
    """Rates and names of the robot's node (the options of ``mini ros2``)."""

    joint_rate_hz: float = 50.0
    camera_fps: float = 15.0
    diagnostics_period_s: float = 1.0
    event_period_s: float = 0.01

    def __post_init__(self) -> None:
        if not 0 < self.joint_rate_hz <= 1000:
            raise ValueError(f"the joint state rate must be in (0, 1000] Hz, got {self.joint_rate_hz}")
        if not 0 < self.camera_fps <= 120:
            raise ValueError(f"the camera rate must be in (0, 120] fps, got {self.camera_fps}")
        for name in ("diagnostics_period_s", "event_period_s"):
            if not 0.001 <= getattr(self, name) <= 60:
                raise ValueError(f"{name} must be in [0.001, 60] s, got {getattr(self, name)}")


@dataclass
class DmsBinding:
    """The decision loop ``mini ros2 --dms`` runs, for ``/dms/set_user`` and ``/dms/rest``."""

    loop: Any
    """The :class:`~dms.loop.DmsLoop` (its ``user_id``, ``stop()`` and ``policies``)."""


class RobotNode:
    """``robot`` (open) on ROS 2 through ``node`` (a :mod:`mini_hw.ros2` node); see the module docstring."""

    def __init__(
        self, robot: Robot, node: Any, types: Any, options: NodeOptions | None = None, *, dms: DmsBinding | None = None
    ) -> None:
        self.robot = robot
        self.node = node
        self.types = types
        self.options = options or NodeOptions()
        self.dms = dms
        self.clock = robot.clock
        self.commands = CommandQueue(self.clock)
        self.outputs = Outputs(robot, self._refused)
        self.outputs.torque_on = dms is not None  # the runtime turns it on at its start
        self._pub: dict[str, Any] = {}
        self._touch: dict[str, Any] = {}
        self._dynamic: dict[str, Any] = {}
        self._telemetry: list[telemetry.Subscription] = []
        self._hri = hri.HriTracker()
        self._speaking = False
        self._last_frame_at: float | None = None
        self._joint_states = JointStates()
        self._images = {"color": ImageCdr(), "depth": ImageCdr()}
        self._infos: dict[str, tuple[Any, StampedCdr]] = {}
        """Each camera_info's CDR (constant but for its stamp) and what it was made of."""
        self._frame_lock = threading.Lock()
        self._next: dict[str, float] = {}
        self._failing: dict[str, float] = {}
        self._stop = threading.Event()
        self._camera_thread: threading.Thread | None = None
        self._event_devices: list[Any] = []
        self._epoch = 0.0
        """Seconds from the robot's clock to the epoch: header stamps are wall time, as ROS expects."""
        self.published: dict[str, int] = {}
        """Messages published per topic (the benchmark and the logs read it)."""

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self) -> None:
        """Declare every topic and service, then listen to the telemetry."""
        robot, n = self.robot, self.node
        self._epoch = unix_time_ns() / 1e9 - self.clock.now()
        present = {kind for kind, device in robot.devices.items() if not is_absent(device)}
        self._event_devices = [robot.devices[k] for k in ("touch", "voice", "tablet") if k in present]
        self._declare("/joint_states", "sensor_msgs/msg/JointState")
        self._declare("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        self._declare("/commands/refused", "std_msgs/msg/String")
        if "camera" in present:
            for name in ("color", "depth"):
                self._declare(f"/camera/{name}/image_raw", "sensor_msgs/msg/Image", bulk=True)
                self._declare(f"/camera/{name}/camera_info", "sensor_msgs/msg/CameraInfo")
        if "touch" in present:
            for pad in robot.touch.pads:
                self._touch[pad] = n.create_publisher(f"/touch/{pad}", "std_msgs/msg/Bool")
        if "voice" in present:
            self._declare("/voice/is_speaking", "std_msgs/msg/Bool")
            self._declare("/humans/voices/tracked", "hri_msgs/msg/IdsList")
            self._declare(f"/humans/voices/{hri.VOICE_ID}/is_speaking", "std_msgs/msg/Bool")
        if "tablet" in present:
            self._declare("/tablet/choice", "std_msgs/msg/String")
        if self.dms is not None:
            self._declare("/dms/state", "mini_msgs/msg/DmsState")
            for name in ("faces", "bodies", "persons"):
                self._declare(f"/humans/{name}/tracked", "hri_msgs/msg/IdsList")
            self._declare("/humans/persons/known", "hri_msgs/msg/IdsList")
        o = self.outputs
        self._command("/joint_goals", "sensor_msgs/msg/JointState", o.joint_goal)
        self._command("/eyes/expression", "std_msgs/msg/String", o.eyes)
        self._command("/leds/heart", "std_msgs/msg/ColorRGBA", o.heart)
        self._command("/leds/cheeks", "std_msgs/msg/ColorRGBA", o.cheeks)
        self._command("/say", "std_msgs/msg/String", o.say)
        n.create_service("/dms/rest", "std_srvs/srv/Trigger", self._on_rest)
        if self.dms is not None:
            n.create_service("/dms/set_user", "mini_msgs/srv/SetUser", self._on_set_user)
        self._listen(telemetry.TOUCH.name, self._on_touch)
        self._listen(telemetry.VOICE.name, self._on_voice)
        self._listen(telemetry.TABLET_EVENT.name, self._on_tablet)
        if "camera" in present:
            self._listen(telemetry.CAMERA.name, self._on_frame)
        if self.dms is not None:
            self._listen(DETECTIONS.name, self._on_detections)
            self._listen(DMS_STATE.name, self._on_dms_state)
        elif "camera" in present:
            self._camera_thread = threading.Thread(target=self._read_camera, name="mini-ros2-camera", daemon=True)
            self._camera_thread.start()
        if self.dms is None and "servos" in present:
            self._torque_on()

    def stop(self) -> None:
        """Stop listening and refuse further commands (the node's entities are the wire's to undeclare)."""
        self._stop.set()
        self.commands.close()
        for sub in self._telemetry:
            sub.close()
        self._telemetry.clear()
        if self._camera_thread is not None:
            self._camera_thread.join(timeout=3.0)
            self._camera_thread = None

    def _declare(self, topic: str, msgtype: str, *, bulk: bool = False) -> None:
        self._pub[topic] = self.node.create_publisher(topic, msgtype, bulk=bulk)

    def _listen(self, name: str, callback: Callable[[float, Any], None]) -> None:
        self._telemetry.append(telemetry.subscribe(lambda topic, t, message: callback(t, message), [name]))

    def _command(self, topic: str, msgtype: str, action: Callable[[Any], None]) -> None:
        def on_message(message: Any) -> None:
            self.commands.submit(lambda: self.outputs.run(topic, lambda: action(message)))

        self.node.create_subscription(topic, msgtype, on_message)

    def _publish(self, topic: str, message: Any, publisher: Any = None) -> None:
        (publisher if publisher is not None else self._pub[topic]).publish(message)
        self.published[topic] = self.published.get(topic, 0) + 1

    def _publish_cdr(self, topic: str, cdr: bytes | bytearray) -> None:
        """Already-serialised CDR (:mod:`mini_hw.ros2.cdr`'s writers: the high-rate topics)."""
        self._pub[topic].publish_cdr(cdr)
        self.published[topic] = self.published.get(topic, 0) + 1

    def _watched(self, topic: str) -> bool:
        publisher = self._pub.get(topic)
        return publisher is not None and bool(publisher.has_subscribers)

    # -- the main thread ---------------------------------------------------------------------------
    def serve_until(self, until: float) -> None:
        """Run commands and the periodic publications until clock time ``until``: the main thread's
        work, between the DMS's ticks (the runtime's ``idle``) or all the time without the DMS."""
        o = self.options
        periods = {"joints": 1.0 / o.joint_rate_hz, "diagnostics": o.diagnostics_period_s}
        if self.dms is None:
            periods["events"] = o.event_period_s
        while not self._stop.is_set():
            self.commands.run_pending()
            now = self.clock.now()
            for name, period in periods.items():
                due = self._next.get(name, now)
                if now >= due:
                    self._next[name] = max(due + period, now - period)  # no burst after a long tick
                    self._periodic(name, now)
            now = self.clock.now()
            if now >= until:
                return
            self.commands.wait(min(until, *self._next.values()) - now)

    def _periodic(self, name: str, now: float) -> None:
        if now < self._failing.get(name, now):
            return
        try:
            if name == "joints":
                if self._watched("/joint_states"):
                    positions = self.robot.servos.positions()
                    self._publish_cdr("/joint_states", self._joint_states.cdr(self._epoch + now, positions))
            elif name == "diagnostics":
                self._diagnostics(now)
            else:
                self._poll_events()
        except HalError as exc:
            if name not in self._failing:
                log.warning("ros2: %s: %s", name, exc)
            self._failing[name] = now + self.options.diagnostics_period_s
        else:
            if self._failing.pop(name, None) is not None:
                log.info("ros2: %s back", name)

    def _diagnostics(self, now: float) -> None:
        robot = self.robot
        drivers = {kind: type(device).__name__ for kind, device in robot.devices.items()}
        self._publish("/diagnostics", diagnostics_message(self.types, self._epoch + now, robot.health(), drivers))
        if "/voice/is_speaking" in self._pub:
            self._publish("/humans/voices/tracked", hri.ids_list(self.types, self._epoch + now, [hri.VOICE_ID]))
            self._publish_speaking()
        if self.dms is None:
            for event in robot.poll_faults():  # with --dms the runtime reports them
                if event.recovered:
                    log.warning("%s recovered", event.device)
                    if event.device == "servos":
                        self._torque_on()
                else:
                    log.warning("%s fault: %s", event.device, event.error)

    def _poll_events(self) -> None:
        for device in self._event_devices:
            if device.is_open:
                device.poll_events()  # the interface publishes each event on the telemetry

    def _torque_on(self) -> None:
        try:
            self.robot.servos.set_torque(True)
            self.outputs.torque_on = True
            log.info("servos: torque on")
        except HalError as exc:
            log.warning("servos: cannot turn the torque on: %s", exc)

    def _refused(self, topic: str, reason: str) -> None:
        log.warning("ros2: %s refused: %s", topic, reason)
        self._publish("/commands/refused", string(self.types, f"{topic}: {reason}"))

    # -- services (on Zenoh's threads; the work is the main thread's) ------------------------------
    def _call(self, work: Callable[[], str]) -> tuple[bool, str]:
        try:
            return True, self.commands.submit(work).result(timeout=SERVICE_TIMEOUT_S)
        except TimeoutError:
            return False, f"the robot did not answer within {SERVICE_TIMEOUT_S:g} s"
        except (HalError, ValueError, RuntimeError) as exc:
            return False, str(exc)

    def _response(self, srvtype: str, ok: bool, message: str) -> Any:
        return self.types[f"{srvtype}_Response"](success=ok, message=message)

    def _on_rest(self, request: Any) -> Any:
        def work() -> str:
            if self.dms is not None:
                self.dms.loop.stop()  # the running behaviour ends (not learned) before the joints rest
            return self.outputs.rest()

        return self._response("std_srvs/srv/Trigger", *self._call(work))

    def _on_set_user(self, request: Any) -> Any:
        user = str(request.user_id)
        if not user or len(user) > MAX_USER_ID or not user.isprintable():
            return self._response("mini_msgs/srv/SetUser", False,
                                  f"a user id is 1-{MAX_USER_ID} printable characters, got {user!r}")  # fmt: skip
        assert self.dms is not None
        loop = self.dms.loop

        def work() -> str:
            before = loop.user_id
            loop.user_id = user
            return f"user {user}" + ("" if before == user else f" (was {before})")

        return self._response("mini_msgs/srv/SetUser", *self._call(work))

    # -- telemetry in, ROS out ---------------------------------------------------------------------
    def _on_touch(self, t: float, message: Any) -> None:
        publisher = self._touch.get(message["pad"])
        if publisher is not None:
            self._publish(f"/touch/{message['pad']}", boolean(self.types, message["touched"]), publisher)

    def _on_voice(self, t: float, message: Any) -> None:
        self._speaking = message["kind"] == "speech_started"
        self._publish_speaking()

    def _publish_speaking(self) -> None:
        msg = boolean(self.types, self._speaking)
        self._publish("/voice/is_speaking", msg)
        self._publish(f"/humans/voices/{hri.VOICE_ID}/is_speaking", msg)

    def _on_tablet(self, t: float, message: Any) -> None:
        if message.get("kind") == "choice":
            text = message.get("choice_text")
            self._publish("/tablet/choice", string(self.types, text if text is not None else str(message["choice"])))

    def _on_frame(self, t: float, frame: RGBDFrame) -> None:
        watched = [n for n in ("color", "depth")
                   if self._watched(f"/camera/{n}/image_raw") or self._watched(f"/camera/{n}/camera_info")]  # fmt: skip
        if not watched:
            return
        last = self._last_frame_at
        if last is not None and frame.timestamp - last < 1.0 / self.options.camera_fps - 1e-3:
            return  # beyond --camera-fps, or the same frame again: not converted, not copied
        self._last_frame_at = frame.timestamp
        stamp = self._epoch + t
        with self._frame_lock:  # one image buffer per topic: one frame at a time
            for name in watched:
                if self._watched(f"/camera/{name}/image_raw"):
                    writer = self._images[name]
                    cdr = (color_image(writer, stamp, frame.color) if name == "color"
                           else depth_image(writer, stamp, frame.depth))  # fmt: skip
                    self._publish_cdr(f"/camera/{name}/image_raw", cdr)
                self._publish_cdr(f"/camera/{name}/camera_info", self._camera_info(name, stamp))

    def _camera_info(self, name: str, stamp: float) -> bytearray:
        """The CDR of ``/camera/<name>/camera_info`` at ``stamp``: rosbags' once per camera info, restamped."""
        info = self.robot.camera.info
        made_of = (info.color_size, info.color_fov_deg) if name == "color" else (info.depth_size, info.depth_fov_deg)
        cached = self._infos.get(name)
        if cached is None or cached[0] != made_of:
            message = camera_info(self.types, 0.0, *made_of, COLOR_FRAME if name == "color" else DEPTH_FRAME)
            cdr = self._pub[f"/camera/{name}/camera_info"].type.serialize(message)
            cached = self._infos[name] = (made_of, StampedCdr(cdr))
        return cached[1].write(*stamp_parts(stamp))

    def _read_camera(self) -> None:
        """Without the DMS: read frames only while an image topic is watched (the read publishes them)."""
        camera = self.robot.camera
        topics = [f"/camera/{n}/{k}" for n in ("color", "depth") for k in ("image_raw", "camera_info")]
        period = 1.0 / self.options.camera_fps
        while not self._stop.is_set():
            if not any(self._watched(topic) for topic in topics) or not camera.is_open:
                self._stop.wait(0.05)
                continue
            try:
                camera.read(timeout=1.0)
            except HalError as exc:
                log.warning("ros2: camera: %s", exc)
                self._stop.wait(1.0)
                continue
            last = self._last_frame_at
            if last is not None:  # the frames --camera-fps leaves out are not read: wait for the next one due
                self._stop.wait(max(0.0, last + period + 0.001 - self.clock.now()))

    def _on_detections(self, t: float, message: Any) -> None:
        faces, body, width, height = hri.detections_of(message)
        tracker = self._hri
        before = set(tracker.face_ids())
        tracker.update(t, faces, body)
        types, stamp = self.types, self._epoch + t
        self._publish("/humans/faces/tracked", hri.ids_list(types, stamp, tracker.face_ids()))
        self._publish("/humans/bodies/tracked", hri.ids_list(types, stamp, [tracker.body] if tracker.body else []))
        for face in tracker.current_faces(t):
            topic = f"/humans/faces/{face.id}/roi"
            publisher = self._dynamic_publisher(topic, "hri_msgs/msg/NormalizedRegionOfInterest2D")
            self._publish(topic, hri.roi(types, stamp, face.box, width, height, COLOR_FRAME), publisher)
        for gone in before - set(tracker.face_ids()):
            self._drop(f"/humans/faces/{gone}/roi")

    def _on_dms_state(self, t: float, state: Any) -> None:
        types, stamp = self.types, self._epoch + t
        if self._watched("/dms/state"):
            self._publish("/dms/state", dms_state(types, stamp, state))
        assert self.dms is not None
        tracked, known, levels = hri.persons(UserPosition(state["user"]), state["user_id"],
                                             self.dms.loop.policies.ids())  # fmt: skip
        self._publish("/humans/persons/tracked", hri.ids_list(types, stamp, tracked))
        self._publish("/humans/persons/known", hri.ids_list(types, stamp, known))
        for person, level in levels.items():
            topic = f"/humans/persons/{person}/engagement_status"
            publisher = self._dynamic_publisher(topic, "hri_msgs/msg/EngagementLevel")
            self._publish(topic, hri.engagement(types, stamp, level), publisher)

    def _dynamic_publisher(self, topic: str, msgtype: str) -> Any:
        publisher = self._dynamic.get(topic)
        if publisher is None:
            publisher = self._dynamic[topic] = self.node.create_publisher(topic, msgtype)
        return publisher

    def _drop(self, topic: str) -> None:
        """Close a topic that is over (a face gone): its publisher leaves the ROS graph."""
        publisher = self._dynamic.pop(topic, None)
        if publisher is not None:
            publisher.close()

