"""A background thread whose failure reaches the caller.

Drivers that must read hardware continuously (a CAN bus, a microphone) run their reader in a
:class:`BackgroundWorker`. If the reader raises, the exception is kept and re-raised, wrapped in a
:class:`DeviceOperationError` naming the device, on the next call to :meth:`raise_if_failed`, which
drivers call at the start of every public operation. Nothing dies silently (python-can's Notifier
is the counter-example).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from mini_hw.errors import DeviceOperationError, HalError


class BackgroundWorker:
    """Runs ``step`` repeatedly in a daemon thread until stopped or until it raises.

    ``step`` should block for at most a short time (it is the unit of cancellation). ``on_error``
    is called from the worker thread with the exception, e.g. to push a fault event.
    """

    def __init__(
        self,
        device: str,
        step: Callable[[], None],
        *,
        on_error: Callable[[BaseException], None] | None = None,
        thread_name: str | None = None,
    ) -> None:
        self.device = device
        self._step = step
        self._on_error = on_error
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=thread_name or f"{device}-worker", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self._step()
            except BaseException as exc:  # noqa: BLE001 - kept and re-raised in the caller's thread
                self._error = exc
                if self._on_error is not None:
                    self._on_error(exc)
                return

    @property
    def error(self) -> BaseException | None:
        return self._error

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def raise_if_failed(self) -> None:
        """Re-raise the worker's exception in the calling thread, if it has one."""
        if self._error is not None:
            if isinstance(self._error, HalError):
                raise self._error
            raise DeviceOperationError(self.device, f"background thread failed: {self._error!r}") from self._error

    def stop(self, timeout: float = 2.0) -> None:
        """Ask the thread to finish and wait for it up to ``timeout`` seconds."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()
