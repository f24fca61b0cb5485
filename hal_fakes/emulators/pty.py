"""A device emulator served on a pseudo-terminal.

The emulator owns the pty master; clients (the drivers) open the slave path with pyserial. The
slave is put in raw mode and the emulator keeps its own slave descriptor open, so a client can
close and reopen the port without the emulator seeing a hang-up. :meth:`PtyEmulator.unplug`
closes both ends, which is what a client sees when a USB adapter is pulled out (reads fail, the
device node disappears); :meth:`PtyEmulator.replug` opens a fresh pty and, with ``link``, points
the same stable path at it (as udev's ``/dev/serial/by-id`` links do), so a driver configured with
that path reconnects.

Everything runs in one loop thread driven by ``select`` (no sleeping, no wall-clock calls):
subclasses implement :meth:`PtyEmulator.on_data` and answer with :meth:`PtyEmulator.send`.
"""

from __future__ import annotations

import abc
import contextlib
import errno
import os
import queue
import select
import signal
import termios
import threading
import tty
from collections import deque
from collections.abc import Callable
from types import FrameType, TracebackType
from typing import Self, TypeVar

from mini_hw.clock import Clock, MonotonicClock

T = TypeVar("T")

_STANDARD_RATES = (
    50,
    75,
    110,
    134,
    150,
    200,
    300,
    600,
    1200,
    1800,
    2400,
    4800,
    9600,
    19200,
    38400,
    57600,
    115200,
    230400,
    460800,
    500000,
    576000,
    921600,
    1000000,
    1152000,
    1500000,
    2000000,
    2500000,
    3000000,
    3500000,
    4000000,
)
_SPEED_OF_CONSTANT: dict[int, int] = {
    getattr(termios, f"B{rate}"): rate for rate in _STANDARD_RATES if hasattr(termios, f"B{rate}")
}


class PtyEmulator(abc.ABC):
    """Base of the serial device emulators: a pty, a loop thread, plug and unplug."""

    def __init__(self, *, link: str | None = None, clock: Clock | None = None, name: str = "emulator") -> None:
        self.clock: Clock = clock if clock is not None else MonotonicClock()
        self.name = name
        self.link = link
        self._master: int | None = None
        self._slave: int | None = None
        self._slave_path = ""
        self._wake_r, self._wake_w = os.pipe()
        self._requests: queue.SimpleQueue[tuple[Callable[[], object], threading.Event, list[object]]] = (
            queue.SimpleQueue()
        )
        self._thread: threading.Thread | None = None
        self._stopping = False
        self._closed = False
        self.bytes_in = 0
        self.bytes_out = 0
        self.pace_baudrate: int | None = None
        """When set, replies are delayed by their wire time at this rate (see :meth:`send_paced`)."""
        self._outbox: deque[tuple[float, bytes]] = deque()
        self._wire_free_at = 0.0
        self._rx_free_at = 0.0
        self.error: BaseException | None = None
        """An exception that ended the loop thread, if any (tests assert it stays None)."""
        self._plug()

    # -- pty lifecycle ---------------------------------------------------------------------------
    def _plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self._slave_path = os.ttyname(slave)
        if self.link:
            tmp = f"{self.link}.{os.getpid()}.tmp"
            if os.path.lexists(tmp):
                os.unlink(tmp)
            os.symlink(self._slave_path, tmp)
            os.replace(tmp, self.link)

    def _unplug(self) -> None:
        self._outbox.clear()
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None
        if self.link and os.path.islink(self.link):
            with contextlib.suppress(OSError):
                os.unlink(self.link)

    @property
    def path(self) -> str:
        """Where clients connect: the stable ``link`` if given, else the pty slave's path."""
        return self.link or self._slave_path

    @property
    def slave_path(self) -> str:
        return self._slave_path

    @property
    def plugged(self) -> bool:
        return self._master is not None

    def client_baudrate(self) -> int | None:
        """The baud rate the client set on its end of the pty (None if not a standard rate).

        A pty carries bytes whatever the rate, but its termios settings are shared by both ends,
        so an emulator can notice a client configured for the wrong rate and stay deaf to it, as
        a real device would (it would only see framing errors).
        """
        if self._slave is None:
            return None
        try:
            speed = termios.tcgetattr(self._slave)[5]
        except termios.error:
            return None
        return _SPEED_OF_CONSTANT.get(speed)

    def unplug(self) -> None:
        """Close the pty as a pulled cable would: clients' reads and writes start failing."""
        self._in_loop(self._unplug)

    def replug(self) -> None:
        """Plug back in on a fresh pty (``link``, if set, follows it)."""

        def plug() -> None:
            if self._master is None:
                self._plug()
                self.on_replug()

        self._in_loop(plug)

    def on_replug(self) -> None:
        """Subclass hook: reset state a power cycle would reset."""

    # -- loop ------------------------------------------------------------------------------------
    def start(self) -> Self:
        """Serve in a daemon thread; returns self."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._serve, name=f"{self.name}-pty", daemon=True)
            self._thread.start()
        return self

    def serve_forever(self) -> None:
        """Serve in the calling thread until :meth:`stop` (from another thread or a signal handler)."""
        self._serve()

    def stop(self) -> None:
        """Stop serving, close the pty and remove the link. Idempotent."""
        if self._closed:
            return
        self._stopping = True
        self._wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(5.0)
        self._unplug()
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._closed = True

    def _wake(self) -> None:
        with contextlib.suppress(OSError):
            os.write(self._wake_w, b"x")

    def _in_loop(self, fn: Callable[[], T]) -> T:
        """Run ``fn`` in the loop thread (so fds never change under its feet) and return its result."""
        if self._thread is None or not self._thread.is_alive() or self._thread is threading.current_thread():
            return fn()
        done = threading.Event()
        result: list[object] = []
        self._requests.put((fn, done, result))
        self._wake()
        if not done.wait(5.0):
            raise RuntimeError(f"{self.name}: emulator loop did not answer")
        if result and isinstance(result[0], BaseException):
            raise result[0]
        return result[0] if result else None  # type: ignore[return-value]

    def call(self, fn: Callable[[], T]) -> T:
        """Run ``fn`` in the emulator's thread: use it to change device state from a test safely."""
        return self._in_loop(fn)

    def _run_requests(self) -> None:
        while True:
            try:
                fn, done, result = self._requests.get_nowait()
            except queue.Empty:
                return
            try:
                result.append(fn())
            except BaseException as exc:  # noqa: BLE001 - handed back to the caller
                result.append(exc)
            done.set()

    def _serve(self) -> None:
        try:
            while not self._stopping:
                fds = [self._wake_r] if self._master is None else [self._wake_r, self._master]
                timeout = self.idle_timeout()
                if self._outbox:
                    due = max(0.0, self._outbox[0][0] - self.clock.now())
                    timeout = due if timeout is None else min(timeout, due)
                ready, _, _ = select.select(fds, [], [], timeout)
                if self._outbox:
                    self._flush_outbox()
                if not ready:
                    self.on_idle()
                    continue
                master = self._master
                if master is not None and master in ready:
                    # Client bytes first, so a request queued after them sees their effect.
                    self._read_master(master)
                if self._wake_r in ready:
                    os.read(self._wake_r, 4096)
                    self._run_requests()
        except BaseException as exc:  # noqa: BLE001 - kept for the test that owns the emulator
            self.error = exc
            raise
        finally:
            self._run_requests()

    def _read_master(self, master: int) -> None:
        try:
            data = os.read(master, 65536)
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EINTR, errno.EIO):  # EIO: no client right now
                return
            raise
        if data:
            self.bytes_in += len(data)
            self.on_data(data)

    def idle_timeout(self) -> float | None:
        """How long the loop may wait without input before :meth:`on_idle` (None = forever)."""
        return None

    def on_idle(self) -> None:
        """Subclass hook, called when :meth:`idle_timeout` expires without input."""

    # -- wire pacing ----------------------------------------------------------------------------
    def wire_time(self, n_bytes: int) -> float:
        """Seconds ``n_bytes`` take on a real wire at :attr:`pace_baudrate` (8N1)."""
        return 0.0 if not self.pace_baudrate else n_bytes * 10 / self.pace_baudrate

    def arrival_time(self, n_bytes: int) -> float:
        """When ``n_bytes`` just read would have finished arriving over a real wire (host to device).

        Bytes queue behind earlier ones still "on the wire", so a packet sent right after another
        (a SYNC_WRITE then a SYNC_READ) arrives only after both crossed it.
        """
        now = self.clock.now()
        if not self.pace_baudrate:
            return now
        self._rx_free_at = max(now, self._rx_free_at) + self.wire_time(n_bytes)
        return self._rx_free_at

    def send_paced(self, data: bytes, *, received_at: float, delay: float = 0.0) -> None:
        """Send ``data`` when a real device would have finished sending it.

        Without :attr:`pace_baudrate` this is :meth:`send`. With it, the bytes leave once the
        request (received at ``received_at``) would have arrived, the device waited ``delay``
        (its return delay) after the wire was free, and the reply itself crossed the wire, so a
        client sees real-bus latencies on a pty. The waiting is a ``select`` timeout on the
        emulator's clock (use a real clock with pacing).
        """
        if not self.pace_baudrate:
            self.send(data)
            return
        start = max(received_at, self._wire_free_at) + delay
        done = start + self.wire_time(len(data))
        self._wire_free_at = done
        self._outbox.append((done, data))

    def _flush_outbox(self) -> None:
        now = self.clock.now()
        while self._outbox and self._outbox[0][0] <= now:
            self.send(self._outbox.popleft()[1])

    def send(self, data: bytes) -> None:
        """Write bytes to the client. Bytes that do not fit the pty's buffer are lost, as on a wire."""
        master = self._master
        if master is None or not data:
            return
        try:
            written = os.write(master, data)
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EIO):
                return
            raise
        self.bytes_out += written

    @abc.abstractmethod
    def on_data(self, data: bytes) -> None:
        """Bytes arrived from the client."""

    # -- context manager -------------------------------------------------------------------------
    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()

    def __del__(self) -> None:  # pragma: no cover - best effort for forgotten emulators
        try:
            if not self._closed:
                self.stop()
        except Exception:
            pass


def serve_cli(emulator: PtyEmulator) -> int:
    """Print the path, serve until SIGINT/SIGTERM, clean up."""

    def stop(signum: int, frame: FrameType | None) -> None:
        emulator._stopping = True
        emulator._wake()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(emulator.path, flush=True)
    try:
        emulator.serve_forever()
    finally:
        emulator.stop()
    return 0
