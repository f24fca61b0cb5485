"""One connection to the body board, shared by the touch and LED drivers.

The touch pads and the LEDs are two HAL devices but one board on one CAN bus. Each
(interface, channel) gets a single :class:`BodyBoardLink`: one python-can bus, one reader thread,
one heartbeat supervisor. :class:`~drivers.bodyboard.touch.CanTouchSensors` and
:class:`~drivers.bodyboard.leds.CanLeds` acquire it when they open and release it when they close
(reference counted: the bus opens with the first device and closes with the last).

The reader is a :class:`~mini_hw.worker.BackgroundWorker`, not a ``can.Notifier``: an exception in
the thread (bus gone, adapter unplugged) is kept and re-raised from the next public call of either
device, and pushed to both devices' fault queues.

The table of open links is the one piece of module-level state in the drivers; it exists because a
robot config builds each device independently from its own table, and two devices on the same
channel must find each other. Entries are removed when their last user closes, so nothing survives
a test.
"""

from __future__ import annotations

import contextlib
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import can

from drivers.bodyboard.protocol import (
    BOARD_TIME_WRAP_MS,
    LED_COMMAND_IDS,
    AckStatus,
    BoardError,
    BoardErrorCode,
    BoardState,
    BodyBoardProtocol,
    Heartbeat,
    LedAck,
    MalformedFrame,
    TouchStatus,
)
from mini_hw.clock import Clock
from mini_hw.device import Device, DeviceHealth
from mini_hw.errors import (
    DeviceClosedError,
    DeviceDisconnectedError,
    DeviceInitError,
    DeviceOperationError,
    DeviceTimeoutError,
    HalError,
)
from mini_hw.worker import BackgroundWorker

REBOOT_JUMP_MS = 1000
"""A board clock going back by more than this (and not wrapping) means the board rebooted."""

RECV_POLL_S = 0.01
"""Longest the reader blocks in ``bus.recv``: the granularity of heartbeat checks and of stop()."""


@dataclass(frozen=True)
class BusParams:
    """How to reach the body board; shared by its touch and LED drivers.

    Two devices on the same ``interface``/``channel`` share one link and must agree on the rest.
    """

    interface: str = "socketcan"
    """Any python-can interface name (``socketcan``, ``pcan``, ``slcan``, ``virtual``...)."""
    channel: str = "can0"
    bitrate: int | None = None
    """Bit rate for interfaces that set it (``None``: leave it as configured, e.g. by ``ip link``)."""
    heartbeat_timeout_s: float = 0.5
    """The board is unhealthy after this long without a heartbeat."""
    ack_timeout_s: float = 0.05
    """How long an LED command waits for the board's acknowledgement (0: do not wait)."""
    open_timeout_s: float = 1.0
    """How long open() waits for the board's first heartbeat."""

    def check_bus_params(self) -> None:
        if not self.interface:
            raise ValueError("interface must be a python-can interface name")
        if not self.channel:
            raise ValueError("channel must not be empty")
        if self.bitrate is not None and self.bitrate <= 0:
            raise ValueError(f"bitrate must be > 0, got {self.bitrate}")
        if not self.heartbeat_timeout_s > 0:
            raise ValueError(f"heartbeat_timeout_s must be > 0, got {self.heartbeat_timeout_s}")
        if not self.ack_timeout_s >= 0:
            raise ValueError(f"ack_timeout_s must be >= 0, got {self.ack_timeout_s}")
        if not self.open_timeout_s > 0:
            raise ValueError(f"open_timeout_s must be > 0, got {self.open_timeout_s}")

    def link_settings(self) -> tuple[Any, ...]:
        return (self.bitrate, self.heartbeat_timeout_s, self.ack_timeout_s, self.open_timeout_s)


@dataclass
class LinkStats:
    """Counters of what the reader saw. Unknown and malformed frames are counted, never fatal."""

    frames: int = 0
    unknown_frames: int = 0
    malformed_frames: int = 0
    error_frames: int = 0
    heartbeats: int = 0
    touch_status: int = 0
    acks: int = 0
    unmatched_acks: int = 0
    board_errors: int = 0
    board_restarts: int = 0
    commands_sent: int = 0
    last_malformed: str = ""


class LinkListener(Protocol):
    """What a device sharing the link is told, from the reader thread or a caller's thread."""

    @property
    def kind(self) -> str: ...

    name: str

    def on_touch_status(self, mask: int, t: float) -> None: ...

    def on_tick(self, now: float) -> None: ...

    def on_board_restart(self, now: float) -> None: ...

    def on_fault(self, error: HalError | None, t: float, recovered: bool) -> None: ...


class BoardClockMapper:
    """Maps the board's millisecond clock onto the host clock.

    Each frame stamped with board time gives one sample ``host_rx - board_time``; that difference
    is the clock offset plus the frame's transport delay, so the smallest recent sample is the best
    estimate of the offset (the frame that travelled fastest). Mapped times are never later than
    the reception time. The 32-bit millisecond counter is unwrapped; a jump backwards of more than
    a second (frames stamped at sampling time may be sent a little out of order, never that much)
    means the board rebooted and the history is dropped.
    """

    def __init__(self, window: int = 64) -> None:
        self._samples: deque[float] = deque(maxlen=window)
        self._last_raw: int | None = None
        self._wraps = 0

    def reset(self) -> None:
        self._samples.clear()
        self._last_raw = None
        self._wraps = 0

    def to_host(self, board_ms: int, rx_time: float) -> float:
        if self._last_raw is not None and board_ms < self._last_raw:
            back = self._last_raw - board_ms
            if back > BOARD_TIME_WRAP_MS // 2:
                self._wraps += 1
            elif back > REBOOT_JUMP_MS:
                self.reset()
        self._last_raw = board_ms
        board_s = (board_ms + self._wraps * BOARD_TIME_WRAP_MS) / 1000.0
        self._samples.append(rx_time - board_s)
        return min(board_s + min(self._samples), rx_time)


class BodyBoardLink:
    """The shared CAN connection to the body board (see the module docstring)."""

    def __init__(
        self,
        params: BusParams,
        clock: Clock,
        *,
        name: str = "bodyboard",
        bus_factory: Callable[..., can.BusABC] | None = None,
    ) -> None:
        self.params = params
        self.clock = clock
        self.name = name
        self.protocol = BodyBoardProtocol()
        self.stats = LinkStats()
        self.board_clock = BoardClockMapper()
        self.firmware: tuple[int, int] | None = None
        self.board_state = BoardState.OK
        self.last_heartbeat_counter: int | None = None
        """The counter of the last heartbeat processed (tests use it to know the reader caught up)."""
        self._bus_factory = bus_factory or can.Bus
        self._bus: can.BusABC | None = None
        self._worker: BackgroundWorker | None = None
        self._users = 0
        self._listeners: list[LinkListener] = []
        self._lock = threading.RLock()
        self._acks = threading.Condition(self._lock)
        self._pending: dict[int, tuple[int, LedAck | None]] = {}
        self._fire_and_forget: set[int] = set()
        self._seq = 0
        self._last_heartbeat: float | None = None
        self._last_uptime: int | None = None
        self._heartbeat_lost = False
        self._first_heartbeat = threading.Event()
        self._healthy = False
        self._health_detail = "no heartbeat yet"

    @property
    def where(self) -> str:
        return f"{self.params.interface}:{self.params.channel}"

    # -- lifecycle ---------------------------------------------------------------------------
    def attach(self, listener: LinkListener) -> None:
        """Register a device and open the bus if it is the first user."""
        # Not under self._lock: opening waits for the reader thread, which takes it. Callers are
        # serialised by the registry lock. The listener is added first so that it sees the board's
        # answer to the status request sent at open (the pads' initial state).
        with self._lock:
            self._listeners.append(listener)
        if self._users == 0:
            try:
                self._open_bus(listener)
            except BaseException:
                with self._lock:
                    self._listeners.remove(listener)
                raise
        with self._lock:
            self._users += 1

    def detach(self, listener: LinkListener) -> bool:
        """Unregister a device; close the bus with the last one. Returns True when closed."""
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)
                self._users -= 1
            if self._users > 0:
                return False
            self._users = 0
        self._close_bus()
        return True

    def _open_bus(self, opener: LinkListener) -> None:
        device = opener.name
        kwargs: dict[str, Any] = {"interface": self.params.interface, "channel": self.params.channel}
        if self.params.bitrate is not None:
            kwargs["bitrate"] = self.params.bitrate
        try:
            self._bus = self._bus_factory(**kwargs)
        except (can.CanError, OSError, ValueError, ImportError) as exc:
            raise DeviceInitError(
                device, f"cannot open CAN interface {self.params.interface!r} channel {self.params.channel!r}: {exc}"
            ) from exc
        self.stats = LinkStats()
        self.board_clock.reset()
        self._first_heartbeat.clear()
        self._last_heartbeat = None
        self._last_uptime = None
        self._heartbeat_lost = False
        self._healthy = False
        self._health_detail = "no heartbeat yet"
        self._worker = BackgroundWorker(
            self.name, self._step, on_error=self._on_worker_error, thread_name=f"bodyboard-{self.where}"
        )
        self._worker.start()
        try:
            self._send(self.protocol.status_request(self._next_seq()), device)
        except HalError as exc:
            self._close_bus()
            raise DeviceInitError(device, f"cannot send on {self.where}: {exc.message}") from exc
        # A real wait: the board answers on its own time, whatever clock the robot runs on.
        if not self._first_heartbeat.wait(self.params.open_timeout_s):
            error = self._worker.error
            self._close_bus()
            detail = f" (reader failed: {error!r})" if error else ""
            raise DeviceInitError(
                device,
                f"no heartbeat from the body board on {self.where} within {self.params.open_timeout_s:g} s: "
                f"is it powered, wired and at the bus bit rate?{detail}",
            )

    def _close_bus(self) -> None:
        worker, bus = self._worker, self._bus
        self._worker, self._bus = None, None
        if worker is not None:
            worker.stop()
        if bus is not None:
            with contextlib.suppress(can.CanError, OSError):  # closing a broken transport must not raise
                bus.shutdown()
        with self._acks:
            self._pending.clear()
            self._acks.notify_all()

    @property
    def is_open(self) -> bool:
        return self._bus is not None

    @property
    def bus(self) -> can.BusABC | None:
        """The python-can bus (for diagnostics; the link owns it)."""
        return self._bus

    @property
    def failed(self) -> bool:
        """True once the reader thread has died; the error is re-raised by every device call."""
        worker = self._worker
        return worker is not None and worker.error is not None

    # -- the reader thread -------------------------------------------------------------------
    def _step(self) -> None:
        bus = self._bus
        if bus is None:
            return
        try:
            msg = bus.recv(timeout=RECV_POLL_S)
        except can.CanError as exc:
            raise DeviceDisconnectedError(self.name, f"CAN receive failed on {self.where}: {exc}") from exc
        now = self.clock.now()
        if msg is not None:
            self.handle(msg, now)
        self.supervise(now)

    def _on_worker_error(self, exc: BaseException) -> None:
        error = exc if isinstance(exc, HalError) else DeviceOperationError(self.name, f"reader thread failed: {exc!r}")
        for listener in list(self._listeners):
            listener.on_fault(error, self.clock.now(), False)
        with self._acks:
            self._acks.notify_all()

    def raise_if_failed(self) -> None:
        worker = self._worker
        if worker is not None:
            worker.raise_if_failed()

    def handle(self, msg: can.Message, now: float) -> None:
        """Process one received frame (called by the reader thread)."""
        with self._lock:
            self.stats.frames += 1
            if msg.is_error_frame:
                self.stats.error_frames += 1
                return
            try:
                decoded = self.protocol.decode(msg)
            except MalformedFrame as exc:
                self.stats.malformed_frames += 1
                self.stats.last_malformed = str(exc)
                return
            if decoded is None:
                self.stats.unknown_frames += 1
                return
            if isinstance(decoded, Heartbeat):
                self._on_heartbeat(decoded, now)
            elif isinstance(decoded, TouchStatus):
                self.stats.touch_status += 1
                t = self.board_clock.to_host(decoded.board_time_ms, now)
                for listener in self._listeners:
                    listener.on_touch_status(decoded.pad_mask, t)
            elif isinstance(decoded, LedAck):
                self._on_ack(decoded)
            elif isinstance(decoded, BoardError):
                self._on_board_error(decoded, now)
            else:
                # A host->board frame (another host on the bus, or our own echoed back): not for us.
                self.stats.unknown_frames += 1

    def _on_heartbeat(self, hb: Heartbeat, now: float) -> None:
        self.stats.heartbeats += 1
        self.last_heartbeat_counter = hb.counter
        restarted = self._last_uptime is not None and hb.uptime_ms < self._last_uptime
        self._last_uptime = hb.uptime_ms
        self.board_clock.to_host(hb.uptime_ms, now)
        if restarted:
            self.board_clock.reset()
            self.board_clock.to_host(hb.uptime_ms, now)
            # The board rebooted (brown-out, watchdog): it lost the LED state; the devices restore it.
            self.stats.board_restarts += 1
            for listener in self._listeners:
                listener.on_board_restart(now)
        self.firmware = hb.firmware
        self._last_heartbeat = now
        self._heartbeat_lost = False
        self.board_state = BoardState(hb.state)
        ok = self.board_state is not BoardState.FAULT
        detail = "" if self.board_state is BoardState.OK else f"board reports state {self.board_state.name.lower()}"
        was = self._healthy
        self._healthy, self._health_detail = ok, detail
        first = not self._first_heartbeat.is_set()
        self._first_heartbeat.set()
        if first:
            return
        if ok and not was:
            self._notify(None, now, recovered=True)
        elif was and not ok:
            self._notify(DeviceOperationError(self.name, f"body board on {self.where} reports a fault"), now)

    def _on_ack(self, ack: LedAck) -> None:
        self.stats.acks += 1
        if ack.seq in self._fire_and_forget:
            self._fire_and_forget.discard(ack.seq)
            return
        entry = self._pending.get(ack.seq)
        if entry is None or entry[0] != ack.acked_id:
            self.stats.unmatched_acks += 1
            return
        self._pending[ack.seq] = (entry[0], ack)
        self._acks.notify_all()

    def _on_board_error(self, err: BoardError, now: float) -> None:
        self.stats.board_errors += 1
        try:
            code = BoardErrorCode(err.code)
            what, affects = code.name.lower(), code.affects
        except ValueError:
            what, affects = f"unknown error code {err.code}", frozenset({"leds", "touch"})
        for listener in self._listeners:
            if listener.kind in affects:
                listener.on_fault(
                    DeviceOperationError(listener.name, f"body board error: {what} (detail {err.detail})"),
                    now,
                    False,
                )

    def supervise(self, now: float) -> None:
        """Heartbeat watchdog and debounce timers; the reader calls it, and so do public calls,
        which makes health deterministic on a simulated clock."""
        with self._lock:
            last = self._last_heartbeat
            if last is not None and self._healthy and now - last > self.params.heartbeat_timeout_s:
                self._healthy = False
                self._heartbeat_lost = True
                self._health_detail = f"no heartbeat for {now - last:.3f} s"
                self._notify(
                    DeviceTimeoutError(
                        self.name,
                        f"no heartbeat from the body board on {self.where} for {now - last:.3f} s "
                        f"(limit {self.params.heartbeat_timeout_s:g} s)",
                    ),
                    now,
                )
            for listener in self._listeners:
                listener.on_tick(now)

    def _notify(self, error: HalError | None, t: float, recovered: bool = False) -> None:
        for listener in self._listeners:
            named = type(error)(listener.name, error.message) if error is not None else None
            listener.on_fault(named, t, recovered)

    def health(self) -> DeviceHealth:
        if self._bus is None:
            return DeviceHealth(False, "link closed")
        worker = self._worker
        if worker is not None and worker.error is not None:
            return DeviceHealth(False, f"reader thread failed: {worker.error}")
        self.supervise(self.clock.now())
        with self._lock:
            return DeviceHealth(self._healthy, self._health_detail)

    # -- sending -----------------------------------------------------------------------------
    def _next_seq(self) -> int:
        with self._lock:
            self._seq = (self._seq + 1) % 256
            return self._seq

    def _send(self, msg: can.Message, device: str) -> None:
        bus = self._bus
        if bus is None:
            raise DeviceDisconnectedError(device, f"CAN link {self.where} is closed")
        try:
            bus.send(msg, timeout=0.1)
        except can.CanError as exc:
            raise DeviceOperationError(device, f"CAN send failed on {self.where}: {exc}") from exc
        with self._lock:
            self.stats.commands_sent += 1

    def send_nowait(self, build: Callable[[int], can.Message], device: str) -> None:
        """Send an LED command without waiting for its acknowledgement (safe from the reader
        thread, which must never wait for an ack it would itself have to read)."""
        seq = self._next_seq()
        with self._lock:
            self._fire_and_forget.add(seq)
        self._send(build(seq), device)

    def request_status(self, device: str) -> None:
        """Ask the board for a heartbeat and a touch status now."""
        self._send(self.protocol.status_request(self._next_seq()), device)

    def command(self, build: Callable[[int], can.Message], device: str) -> None:
        """Send the LED command ``build(seq)`` and wait for the board's acknowledgement.

        Raises :class:`DeviceTimeoutError` if no ack arrives within ``ack_timeout_s`` (a real
        wait: it measures the bus, not the robot's clock) and :class:`DeviceOperationError` if the
        board rejects the command.
        """
        self.raise_if_failed()
        with self._lock:
            lost = self._heartbeat_lost
            detail = self._health_detail
        if lost:
            # Fail fast: the loop must not wait ack_timeout_s on every command to a silent board.
            raise DeviceTimeoutError(device, f"the body board on {self.where} is not answering ({detail})")
        seq = self._next_seq()
        msg = build(seq)
        if msg.arbitration_id not in LED_COMMAND_IDS:
            raise ValueError(f"0x{msg.arbitration_id:03X} is not an LED command")
        wait = self.params.ack_timeout_s
        with self._lock:
            if wait > 0:
                self._pending[seq] = (msg.arbitration_id, None)
        try:
            self._send(msg, device)
            if wait <= 0:
                return
            with self._acks:
                got = self._acks.wait_for(lambda: self._ack_or_failure(seq), timeout=wait)
                entry = self._pending.get(seq)
            self.raise_if_failed()
            ack = entry[1] if entry else None
            if not got or ack is None:
                name = self.protocol.db.get_message_by_frame_id(msg.arbitration_id).name
                raise DeviceTimeoutError(
                    device, f"the body board did not acknowledge {name} (seq {seq}) within {wait * 1000:.0f} ms"
                )
            if ack.status != AckStatus.OK:
                try:
                    reason = AckStatus(ack.status).name.lower()
                except ValueError:
                    reason = f"status {ack.status}"
                raise DeviceOperationError(device, f"the body board rejected the command: {reason}")
        finally:
            with self._lock:
                self._pending.pop(seq, None)

    def _ack_or_failure(self, seq: int) -> bool:
        entry = self._pending.get(seq)
        worker = self._worker
        return entry is None or entry[1] is not None or worker is None or worker.error is not None


# -- the shared table ------------------------------------------------------------------------
@dataclass
class _Registry:
    lock: threading.Lock = field(default_factory=threading.Lock)
    links: dict[tuple[str, str], BodyBoardLink] = field(default_factory=dict)


_REGISTRY = _Registry()


def acquire_link(params: BusParams, clock: Clock, device: str, listener: LinkListener) -> BodyBoardLink:
    """The link for ``params.interface``/``params.channel``, opened, with ``listener`` attached."""
    key = (params.interface, params.channel)
    with _REGISTRY.lock:
        link = _REGISTRY.links.get(key)
        if link is not None:
            if link.params.link_settings() != params.link_settings():
                raise DeviceInitError(
                    device,
                    f"the body board on {link.where} is already open with other settings "
                    f"({link.params.link_settings()} vs {params.link_settings()}); give both devices the same",
                )
            if link.clock is not clock:
                raise DeviceInitError(device, f"devices sharing the body board on {link.where} must share one clock")
        else:
            link = BodyBoardLink(params, clock, name=device)
            _REGISTRY.links[key] = link
        try:
            link.attach(listener)
        except BaseException:
            if link._users == 0:
                _REGISTRY.links.pop(key, None)
            raise
        return link


def release_link(link: BodyBoardLink, listener: LinkListener) -> None:
    """Detach ``listener``; the last one closes the bus and forgets the link."""
    key = (link.params.interface, link.params.channel)
    with _REGISTRY.lock:
        if link.detach(listener) and _REGISTRY.links.get(key) is link:
            del _REGISTRY.links[key]


def open_links() -> list[BodyBoardLink]:
    """Links currently open (for diagnostics and tests)."""
    with _REGISTRY.lock:
        return list(_REGISTRY.links.values())


class LinkedDevice(Device):
    """What the touch and LED drivers share: the board's link, released on close."""

    _link: BodyBoardLink | None = None

    def _close(self) -> None:
        link, self._link = self._link, None
        if link is not None:
            release_link(link, self)  # type: ignore[arg-type]

    def health(self) -> DeviceHealth:
        if not self.is_open or self._link is None:
            return DeviceHealth(False, "closed")
        return self._link.health()

    @property
    def stats(self) -> LinkStats:
        """Frame counters of the shared link (unknown, malformed, heartbeats...)."""
        if self._link is None:
            raise DeviceClosedError(self.name, "device is not open (call open() first)")
        return self._link.stats

    @property
    def link(self) -> BodyBoardLink | None:
        return self._link

    def _require_link(self) -> BodyBoardLink:
        """The open link (re-raising a failure of its reader thread)."""
        link = self._link
        if link is None:
            raise DeviceClosedError(self.name, "device is not open (call open() first)")
        link.raise_if_failed()
        return link
