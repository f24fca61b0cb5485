"""The zenoh driver of the input devices: camera, touch pads, voice activity and tablet."""

from __future__ import annotations

import threading
from typing import Any

import zenoh

from drivers.zenoh.base import EventDevice, ZenohDevice
from drivers.zenoh.codec import (
    Args,
    WireError,
    content_to_wire,
    tablet_event_from_wire,
    touch_event_from_wire,
    voice_event_from_wire,
)
from drivers.zenoh.frames import decode_frame, read_header
from drivers.zenoh.link import RobotLink
from mini_hw.clock import Clock, deadline
from mini_hw.devices import (
    Camera,
    CameraInfo,
    RGBDFrame,
    Tablet,
    TabletContent,
    TabletEvent,
    TabletInfo,
    TouchEvent,
    TouchSensors,
    VoiceActivity,
    VoiceEvent,
)
from mini_hw.errors import DeviceDisconnectedError, DeviceTimeoutError, FrameError

ALIVE_CHECK_S = 0.25
"""How often a camera read waiting for a frame checks that the robot is still there."""


class ZenohCamera(ZenohDevice, Camera):
    """The robot's camera: frames arrive on ``mini/<robot>/camera/frame`` at the served rate."""

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._info = CameraInfo()
        self._cond = threading.Condition()
        self._latest: tuple[bytes, float] | None = None
        self._latest_number = -1
        self._returned_number = -1

    @property
    def info(self) -> CameraInfo:
        """The robot camera's description, fetched at open (the DS325's before)."""
        return self._info

    def _start(self, link: RobotLink) -> None:
        a = Args(self._checked(link.call("describe"), dict), self.name)
        try:
            self._info = CameraInfo(
                color_size=_pair(a, "color_size", int), depth_size=_pair(a, "depth_size", int), fps=a.number("fps"),
                depth_fov_deg=_pair(a, "depth_fov_deg", float), color_fov_deg=_pair(a, "color_fov_deg", float),
                depth_range_mm=_pair(a, "depth_range_mm", int),
            )
        except WireError as exc:
            raise DeviceDisconnectedError(self.name, f"robot camera description: {exc.message}") from None
        self._returned_number = -1
        link.subscribe("frame", self._on_frame)

    def _on_frame(self, sample: zenoh.Sample) -> None:
        received = self.clock.now()
        data = sample.payload.to_bytes()
        try:
            number = read_header(data, self.name).frame_number
        except FrameError:
            return
        with self._cond:
            self._latest = (data, received)
            self._latest_number = number
            self._cond.notify_all()

    def _read(self, timeout: float | None) -> RGBDFrame:
        until = deadline(self.clock, timeout)
        with self._cond:
            while self._latest is None or self._latest_number == self._returned_number:
                if not self.link.alive:
                    raise DeviceDisconnectedError(self.name, f"robot {self.params.robot!r} is gone")
                left = None if until is None else max(0.0, until - self.clock.now())
                if left == 0:
                    raise DeviceTimeoutError(self.name, f"no frame from robot {self.params.robot!r} within {timeout} s")
                self._cond.wait(ALIVE_CHECK_S if left is None else min(left, ALIVE_CHECK_S))
            data, received = self._latest
            self._returned_number = self._latest_number
        stamp = self.link.local_time(read_header(data, self.name).timestamp, received)
        return decode_frame(data, self.name, stamp)


def _pair(a: Args, key: str, kind: type) -> Any:
    items = a.array(key)
    if len(items) != 2:
        raise WireError(a.device, f"field {key!r} must have 2 items")
    pair = Args({"0": items[0], "1": items[1]}, a.device, f"{key}.")
    return (pair.integer("0"), pair.integer("1")) if kind is int else (pair.number("0"), pair.number("1"))


class ZenohTouchSensors(EventDevice, TouchSensors):
    """The robot's touch pads; their names come from the robot at open."""

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._pads: tuple[str, ...] = ()

    @property
    def pads(self) -> tuple[str, ...]:
        return self._pads

    def _start(self, link: RobotLink) -> None:
        a = Args(self._checked(link.call("describe"), dict), self.name)
        self._pads = tuple(a.texts("pads"))
        self._subscribe_events(link, touch_event_from_wire)

    def _state(self) -> dict[str, bool]:
        state = self._checked(self._call("state"), dict)
        a = Args(state, self.name)
        return {pad: a.flag(pad) for pad in state}

    def _poll_events(self) -> list[TouchEvent]:
        return self._drain()


class ZenohVoiceActivity(EventDevice, VoiceActivity):
    """The robot's voice activity detector."""

    def _start(self, link: RobotLink) -> None:
        self._subscribe_events(link, voice_event_from_wire)

    def _is_speech(self) -> bool:
        return bool(self._checked(self._call("is_speech"), bool))

    def _poll_events(self) -> list[VoiceEvent]:
        return self._drain()


class ZenohTablet(EventDevice, Tablet):
    """The robot's tablet. The robot numbers the screens itself; events are translated back to
    the ids this client's ``show()`` returned (events of screens another client showed keep the
    robot's id)."""

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._ids: dict[int, int] = {}
        self._info = TabletInfo()

    @property
    def info(self) -> TabletInfo:
        """What the robot's tablet shows, fetched at open (the defaults before)."""
        return self._info

    def _start(self, link: RobotLink) -> None:
        a = Args(self._checked(link.call("describe"), dict), self.name)
        try:
            media = a.table("media_types")
            self._info = TabletInfo(
                media_types={kind: tuple(media.texts(kind)) for kind in media.data},
                max_options=a.integer("max_options"), max_text_chars=a.integer("max_text_chars"),
            )
        except (WireError, ValueError) as exc:
            raise DeviceDisconnectedError(self.name, f"robot tablet description: {exc}") from None

        def parse(a: Args, timestamp: float) -> TabletEvent:
            robot_id = a.integer("content_id")
            return tablet_event_from_wire(a, timestamp, self._ids.get(robot_id, robot_id))

        self._subscribe_events(link, parse)

    def _show(self, content: TabletContent, content_id: int) -> None:
        robot_id = self._checked(self._call("show", content=content_to_wire(content)), int)
        self._ids[robot_id] = content_id
        while len(self._ids) > 1000:
            del self._ids[next(iter(self._ids))]

    def _clear(self) -> None:
        self._call("clear")

    def _poll_events(self) -> list[TabletEvent]:
        return self._drain()
