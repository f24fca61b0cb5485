"""What every ``driver = "zenoh"`` device shares: the link to the robot, health, faults and an
event buffer for input devices."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, Generic, TypeVar

import zenoh

from drivers.zenoh.codec import Args, WireError, decode_object, encode, error_from_wire
from drivers.zenoh.keys import READS
from drivers.zenoh.link import RobotLink, ZenohParams
from mini_hw.clock import Clock
from mini_hw.device import Device, DeviceHealth
from mini_hw.errors import DeviceClosedError, DeviceDisconnectedError, DeviceTimeoutError, HalError
from mini_hw.events import EventQueue

E = TypeVar("E")



class ZenohDevice(Device):
    """Mixed in before a device interface: ``class ZenohLeds(ZenohDevice, Leds)``.

    ``open()`` connects to the robot and waits for its liveliness token; the interface's public
    methods validate every argument locally (with the robot's own joint limits and pad names,
    fetched at open) before a hook sends the command.
    """

    Params = ZenohParams
    params: ZenohParams

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._link: RobotLink | None = None
        self.commands_sent = 0
        """Commands sent to the robot so far; an argument the interface refuses never gets here."""

    def _open(self) -> None:
        link = RobotLink(self.params, self.kind, self.name, self.clock, self._on_presence)
        link.open()
        try:
            link.subscribe("faults", self._on_fault)
            self._start(link)
        except BaseException:
            link.close()
            raise
        self._link = link

    def _start(self, link: RobotLink) -> None:
        """Driver hook: fetch the device's description, subscribe to its publications."""

    def _close(self) -> None:
        if self._link is not None:
            self._link.close()
            self._link = None

    @property
    def link(self) -> RobotLink:
        if self._link is None:
            raise DeviceClosedError(self.name, "device is not open (call open() first)")
        return self._link

    def _call(self, method: str, **args: Any) -> Any:
        link = self.link
        command = method not in READS
        if command:
            self.commands_sent += 1
        return link.call(method, args, command=command)

    def health(self) -> DeviceHealth:
        """The robot's own health of this device, or why it cannot be reached."""
        if not self.is_open or self._link is None:
            return DeviceHealth(False, "closed")
        if not self._link.alive:
            return DeviceHealth(False, f"robot {self.params.robot!r} is not reachable at {self.params.connect}")
        try:
            a = Args(self._checked(self._call("health"), dict), self.name)
            return DeviceHealth(a.flag("ok"), a.text("detail", ""))
        except HalError as exc:
            return DeviceHealth(False, str(exc))

    def _checked(self, value: Any, cls: type, what: str = "reply") -> Any:
        """``value`` if it is a ``cls``; otherwise the robot answered nonsense."""
        if not isinstance(value, cls):
            raise DeviceDisconnectedError(self.name, f"robot {what} is a {type(value).__name__}, not {cls.__name__}")
        return value

    def _on_presence(self, present: bool) -> None:
        error = None if present else DeviceDisconnectedError(self.name, f"robot {self.params.robot!r} went away")
        self._report_fault(error, recovered=present)

    def _on_fault(self, sample: zenoh.Sample) -> None:
        try:
            a = Args(decode_object(sample.payload.to_bytes(), self.name, "fault"), self.name)
            error = a.raw("error")
            recovered = bool(a.raw("recovered", False))
        except WireError:
            return
        exc = error_from_wire(encode(error), self.name) if isinstance(error, dict) else None
        self._report_fault(exc, recovered=recovered)


class RemoteEvents(Generic[E]):
    """The events an input device received from the robot, waiting for ``poll_events()``.

    Events carry the robot's sequence number: a gap counts as :attr:`lost`, and
    :meth:`wait_for` lets a caller wait until every event the robot published is here.
    """

    def __init__(self) -> None:
        self._queue: EventQueue[E] = EventQueue()
        self._cond = threading.Condition()
        self._seq = 0
        self.lost = 0

    def receive(self, seq: int, event: E) -> None:
        with self._cond:
            if seq <= self._seq:  # the robot restarted and counts from 1 again
                self._seq = 0
            self.lost += max(0, seq - self._seq - 1)
            self._seq = seq
            self._queue.put(event)
            self._cond.notify_all()

    def reset(self) -> None:
        with self._cond:
            self._seq = 0

    def drain(self) -> list[E]:
        return self._queue.drain()

    def wait_for(self, seq: int, timeout: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self._seq >= seq, timeout)


class EventDevice(ZenohDevice):
    """An input device: events arrive on ``mini/<robot>/<device>/events``."""

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._events: RemoteEvents[Any] = RemoteEvents()

    def _subscribe_events(self, link: RobotLink, parse: Callable[[Args, float], Any]) -> None:
        def on_event(sample: zenoh.Sample) -> None:
            received = self.clock.now()
            try:
                a = Args(decode_object(sample.payload.to_bytes(), self.name, "event"), self.name)
                seq = a.integer("seq")
                event = parse(a, link.local_time(a.number("timestamp"), received))
            except (WireError, ValueError):
                return  # not an event of this layout: ignored (a robot of another version)
            self._events.receive(seq, event)

        link.subscribe("events", on_event)

    def _on_presence(self, present: bool) -> None:
        self._events.reset()
        super()._on_presence(present)

    def _drain(self) -> list[Any]:
        events = self._events.drain()
        if not events:
            self.link.require_alive()  # events received before the robot went are still returned
        return events

    def sync_events(self, timeout: float | None = None) -> None:
        """Make the robot publish its pending events now and wait until they all arrived here.

        After it returns, ``poll_events()`` holds every event the robot had at the time of the
        call (tests and scripts use it instead of sleeping).
        """
        self._require_open()
        wait = self.params.timeout_s if timeout is None else timeout
        last = self._checked(self._call("flush"), int)
        if not self._events.wait_for(last, wait):
            raise DeviceTimeoutError(self.name, f"events up to #{last} did not arrive within {wait} s")
