"""One connection to the body board: the shared resource of its touch and LED drivers.

The touch pads and the LEDs are two HAL devices but one board on one CAN bus. The config declares
the board once (``[resources.<name>]`` with ``type = "bodyboard"``, see :mod:`mini_hw.resources`)
and both devices name it; the robot opens this :class:`BodyBoardLink` (one python-can bus, one
reader thread, one heartbeat supervisor) before them and closes it after them. The devices attach
to it as listeners when they open and detach when they close; nothing is module-level state.

The reader is a :class:`~mini_hw.worker.BackgroundWorker`, not a ``can.Notifier``: an exception in
the thread is kept and re-raised from the next public call of either device, and pushed to both
devices' fault queues. A lost bus is not such an exception: when python-can's transport fails
(adapter unplugged, the socketcand server gone: every error of :data:`~drivers.bodyboard.transport.
TRANSPORT_ERRORS`, or a closed connection, :mod:`drivers.bodyboard.transport`), the link reports one
:class:`~mini_hw.errors.DeviceDisconnectedError` to both devices, fails LED commands fast, and the
reader reopens the bus every ``reconnect_interval_s``; at the board's first heartbeat on the new bus
each device is restored (the LEDs sent their state again) and reported recovered.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from typing import Any

import can

from drivers.bodyboard.acks import PendingAcks
from drivers.bodyboard.board_clock import BoardClockMapper
from drivers.bodyboard.frames import FrameHandling
from drivers.bodyboard.listener import LinkListener
from drivers.bodyboard.params import BodyBoardParams
from drivers.bodyboard.protocol import (
    LED_COMMAND_IDS,
    AckStatus,
    BoardState,
    BodyBoardProtocol,
)
from drivers.bodyboard.stats import LinkStats
from drivers.bodyboard.transport import (
    TRANSPORT_ERRORS,
    closed_by_peer,
    describe,
    hides_a_closed_connection,
    open_bus,
)
from mini_hw.clock import Clock
from mini_hw.device import DeviceHealth
from mini_hw.errors import (
    DeviceDisconnectedError,
    DeviceInitError,
    DeviceOperationError,
    DeviceTimeoutError,
    HalError,
)
from mini_hw.resources import Resource
from mini_hw.worker import BackgroundWorker

RECV_POLL_S = 0.01
"""Longest the reader blocks in ``bus.recv``: the granularity of heartbeat checks and of stop()."""


class BodyBoardLink(FrameHandling, Resource):
    """The shared CAN connection to the body board (see the module docstring): resource type
    ``"bodyboard"``."""

    Params = BodyBoardParams
    params: BodyBoardParams
    type_name = "bodyboard"

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None) -> None:
        super().__init__(params, clock=clock, name=name or "bodyboard")
        self.protocol = BodyBoardProtocol()
        self.stats = LinkStats()
        self.board_clock = BoardClockMapper()
        self.firmware: tuple[int, int] | None = None
        self.board_state = BoardState.OK
        self.last_heartbeat_counter: int | None = None
        """The counter of the last heartbeat processed (tests use it to know the reader caught up)."""
        self._bus: can.BusABC | None = None
        self._opened = False
        self._lost: HalError | None = None
        """Why the bus is lost (the reader reopens it), or None while it works."""
        self._broken: HalError | None = None
        """A send failed in a caller's thread: the reader drops the bus at its next step."""
        self._silent: HalError | None = None
        """The heartbeat loss (already reported) that made the reader drop a network bus."""
        self._restoring = False
        self._next_reconnect = self._reopened_at = 0.0
        self._pause = threading.Event()  # never set: the reader waits on it between reconnections
        self._worker: BackgroundWorker | None = None
        self._listeners: list[LinkListener] = []
        self._lock = threading.RLock()
        self._acks = PendingAcks(self._lock)
        self._seq = 0
        self._last_heartbeat: float | None = None
        self._last_uptime: int | None = None
        self._last_boot: int | None = None
        self._heartbeat_lost = False
        self._first_heartbeat = threading.Event()
        self._healthy = False
        self._health_detail = "no heartbeat yet"

    @property
    def where(self) -> str:
        return f"{self.params.interface}:{self.params.channel}"

    # -- the devices -------------------------------------------------------------------------
    def attach(self, listener: LinkListener) -> None:
        """Register a device (it is told of frames and faults from now on)."""
        if not self.is_open:
            raise DeviceInitError(
                listener.name,
                f"the body board link {self.name!r} on {self.where} is not open: open it before its devices "
                "(Robot.open does)",
            )
        if listener.clock is not self.clock:
            raise DeviceInitError(
                listener.name, f"devices sharing the body board on {self.where} must share its clock"
            )
        with self._lock:
            if listener not in self._listeners:
                self._listeners.append(listener)

    @property
    def attached(self) -> tuple[str, ...]:
        """Names of the devices attached now."""
        with self._lock:
            return tuple(listener.name for listener in self._listeners)

    def detach(self, listener: LinkListener) -> None:
        """Unregister a device; the link stays open for the others (its owner closes it)."""
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    # -- lifecycle ---------------------------------------------------------------------------
    def open(self) -> None:
        """Open the bus, start the reader and wait for the board's first heartbeat."""
        if self.is_open:
            return
        self._bus = open_bus(self.params, self.name)
        self._opened = True
        self.stats = LinkStats()
        self.board_clock.reset()
        self._first_heartbeat.clear()
        self._last_heartbeat = None
        self._last_uptime = self._last_boot = None
        self._heartbeat_lost = False
        self._lost = self._broken = None
        self._restoring = False
        self._healthy = False
        self._health_detail = "no heartbeat yet"
        self._worker = BackgroundWorker(
            self.name, self._step, on_error=self._on_worker_error, thread_name=f"bodyboard-{self.where}"
        )
        self._worker.start()
        try:
            self._send(self.protocol.status_request(self._next_seq()), self.name)
        except HalError as exc:
            self.close()
            raise DeviceInitError(self.name, f"cannot send on {self.where}: {exc.message}") from exc
        # A real wait: the board answers on its own time, whatever clock the robot runs on.
        if not self._first_heartbeat.wait(self.params.open_timeout_s):
            error = self._worker.error if self._worker is not None else None
            lost = self._lost
            self.close()
            detail = f" (reader failed: {error!r})" if error else f" ({lost.message})" if lost else ""
            raise DeviceInitError(
                self.name,
                f"no heartbeat from the body board on {self.where} within {self.params.open_timeout_s:g} s: "
                f"is it powered, wired and at the bus bit rate?{detail}",
            )

    def close(self) -> None:
        """Stop the reader and shut the bus down (never raises for a broken transport)."""
        self._opened = False  # from now on the reader reopens nothing
        worker, self._worker = self._worker, None
        if worker is not None:
            worker.stop()
        bus, self._bus = self._bus, None
        if bus is not None:
            with contextlib.suppress(*TRANSPORT_ERRORS):  # closing a broken transport must not raise
                bus.shutdown()
        self._acks.wake_all(clear=True)

    @property
    def is_open(self) -> bool:
        return self._opened

    @property
    def bus(self) -> can.BusABC | None:
        """The python-can bus (for diagnostics; the link owns it); None while it is lost."""
        return self._bus

    @property
    def lost(self) -> HalError | None:
        """Why the bus is lost now (the reader is reopening it), or None."""
        return self._lost

    @property
    def failed(self) -> bool:
        """True once the reader thread has died; the error is re-raised by every device call."""
        worker = self._worker
        return worker is not None and worker.error is not None

    # -- the reader thread -------------------------------------------------------------------
    def _step(self) -> None:
        bus = self._bus
        if not self._opened:
            return
        if bus is None:
            self._reconnect_if_due()
        elif self._broken is not None:
            broken = self._broken
            self._lose(broken, reported=broken is self._silent)
        elif self._reopened_in_vain():
            assert self._lost is not None
            self._lose(self._lost, reported=True)  # reopened, but no board answers on it: maybe a dead server again
        else:
            try:
                msg = bus.recv(timeout=RECV_POLL_S)
            except TRANSPORT_ERRORS as exc:
                self._lose(DeviceDisconnectedError(self.name, f"CAN receive failed on {self.where}: {describe(exc)}"))
                msg = None
            if msg is not None:
                self.handle(msg, self.clock.now())
            elif self._bus is bus and hides_a_closed_connection(self.params) and closed_by_peer(bus):
                # Nothing came: a closed connection reads as a quiet bus, polled at a whole core
                # (:mod:`drivers.bodyboard.transport`); lose it now, not at the heartbeat timeout.
                self._lose(DeviceDisconnectedError(self.name, f"the CAN server {self.where} closed the connection"))
        self.supervise(self.clock.now())

    # -- a lost bus ----------------------------------------------------------------------------
    def _lose(self, error: HalError, *, reported: bool = False) -> None:
        """The bus failed (reader thread): drop it, report it once (unless ``reported`` already, as
        a lost heartbeat), and reopen it from now on."""
        bus, self._bus = self._bus, None
        if bus is not None:
            with contextlib.suppress(*TRANSPORT_ERRORS):
                bus.shutdown()
        now = self.clock.now()
        with self._lock:
            self._broken = self._silent = None
            self._lost = error
            self._restoring = False
            self._healthy = False
            self._heartbeat_lost = True
            self._health_detail = f"{error.message}; reopening it every {self.params.reconnect_interval_s:g} s"
            self.stats.bus_losses += 1
            if not reported:
                self._notify(error, now)
        self._acks.wake_all()
        self._next_reconnect = time.monotonic()  # at once: a server that restarts is back quickly

    def _reopened_in_vain(self) -> bool:
        """A network bus reopened this long ago and still no heartbeat: its server may have died
        again under python-can's client, which cannot tell (:mod:`drivers.bodyboard.transport`)."""
        if not (self._restoring and self._lost is not None and hides_a_closed_connection(self.params)):
            return False
        patience = max(self.params.heartbeat_timeout_s, self.params.reconnect_interval_s)
        return time.monotonic() - self._reopened_at > patience

    def _lost_bus(self, device: str, lost: HalError) -> DeviceDisconnectedError:
        return DeviceDisconnectedError(device, f"the CAN bus {self.where} is lost (reopening it): {lost.message}")

    def _reconnect_if_due(self) -> None:
        """Try to reopen the lost bus when due (real time: it is the bus's time, not the robot's)."""
        wait = self._next_reconnect - time.monotonic()
        if wait > 0:
            self._pause.wait(min(wait, RECV_POLL_S * 5))
            return
        self._next_reconnect = time.monotonic() + self.params.reconnect_interval_s
        try:
            bus = open_bus(self.params, self.name)
        except DeviceInitError as exc:
            with self._lock:
                self._health_detail = (f"the CAN bus {self.where} is lost, reopening it every "
                                       f"{self.params.reconnect_interval_s:g} s: {exc.message}")  # fmt: skip
            return
        with self._lock:
            self._restoring = True
            self._reopened_at = time.monotonic()
            self._bus = bus
            self.stats.reconnects += 1
        try:
            self._send(self.protocol.status_request(self._next_seq()), self.name)
        except HalError as exc:
            self._lose(exc)

    def _on_worker_error(self, exc: BaseException) -> None:
        error = exc if isinstance(exc, HalError) else DeviceOperationError(self.name, f"reader thread failed: {exc!r}")
        for listener in list(self._listeners):
            listener.on_fault(error, self.clock.now(), False)
        self._acks.wake_all()

    def raise_if_failed(self) -> None:
        worker = self._worker
        if worker is not None:
            worker.raise_if_failed()

    def supervise(self, now: float) -> None:
        """Heartbeat watchdog and debounce timers; the reader calls it, and so do public calls,
        which makes health deterministic on a simulated clock."""
        with self._lock:
            last = self._last_heartbeat
            if last is not None and self._healthy and now - last > self.params.heartbeat_timeout_s:
                self._healthy = False
                self._heartbeat_lost = True
                self._health_detail = f"no heartbeat for {now - last:.3f} s"
                silent = DeviceTimeoutError(
                    self.name,
                    f"no heartbeat from the body board on {self.where} for {now - last:.3f} s "
                    f"(limit {self.params.heartbeat_timeout_s:g} s)",
                )
                self._notify(silent, now)
                if hides_a_closed_connection(self.params) and self._bus is not None and self._broken is None:
                    self._silent = self._broken = silent  # the server may be gone: reopen the bus
            for listener in self._listeners:
                listener.on_tick(now)

    def _notify(self, error: HalError | None, t: float, recovered: bool = False) -> None:
        for listener in self._listeners:
            named = type(error)(listener.name, error.message) if error is not None else None
            listener.on_fault(named, t, recovered)

    def health(self) -> DeviceHealth:
        if not self._opened:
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
            lost = self._lost
            if self._opened and lost is not None:
                raise self._lost_bus(device, lost)
            raise DeviceDisconnectedError(device, f"CAN link {self.where} is closed")
        try:
            bus.send(msg, timeout=0.1)
        except TRANSPORT_ERRORS as exc:
            if isinstance(exc, can.CanError) and not isinstance(exc, OSError):
                raise DeviceOperationError(device, f"CAN send failed on {self.where}: {describe(exc)}") from exc
            # The socket itself failed (BrokenPipeError, ConnectionResetError...): the bus is gone.
            error = DeviceDisconnectedError(device, f"CAN send failed on {self.where}: {exc!r}")
            if self._bus is bus:
                self._broken = DeviceDisconnectedError(self.name, error.message)
            raise error from exc
        with self._lock:
            self.stats.commands_sent += 1

    def send_nowait(self, build: Callable[[int], can.Message], device: str) -> None:
        """Send an LED command without waiting for its acknowledgement (safe from the reader
        thread, which must never wait for an ack it would itself have to read)."""
        seq = self._next_seq()
        self._acks.fire_and_forget(seq)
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
            bus_lost = self._lost
        if bus_lost is not None:
            raise self._lost_bus(device, bus_lost)
        if lost:
            # Fail fast: the loop must not wait ack_timeout_s on every command to a silent board.
            raise DeviceTimeoutError(device, f"the body board on {self.where} is not answering ({detail})")
        seq = self._next_seq()
        msg = build(seq)
        if msg.arbitration_id not in LED_COMMAND_IDS:
            raise ValueError(f"0x{msg.arbitration_id:03X} is not an LED command")
        wait = self.params.ack_timeout_s
        if wait <= 0:
            self._send(msg, device)
            return
        self._acks.expect(seq, msg.arbitration_id)
        try:
            self._send(msg, device)
        except BaseException:
            self._acks.forget(seq)
            raise
        ack = self._acks.wait(
            seq, wait, lambda: self._worker is None or self._worker.error is not None or self._lost is not None
        )
        self.raise_if_failed()
        bus_lost = self._lost
        if ack is None and bus_lost is not None:
            raise DeviceDisconnectedError(device, f"the CAN bus {self.where} was lost: {bus_lost.message}")
        if ack is None:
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
