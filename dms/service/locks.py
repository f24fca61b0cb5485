"""One service per learning database: a file lock next to it, with the holder written down.

Two ``mini run`` on one database would each load the learning, then overwrite each other's
(last writer wins). The service takes ``<db>.lock`` (``filelock``, an ``flock`` that the kernel
drops when the process dies, so ``kill -9`` leaves no stale lock) and records who holds it in
``<db>.lock.holder``, so the second one refuses with one line naming the first. Serial ports are
locked by the drivers themselves (pyserial's ``exclusive=True``, see ``drivers/serial_port.py``).
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from types import TracebackType

from filelock import FileLock, Timeout


class AlreadyRunningError(RuntimeError):
    """Another process holds the lock; the message names it."""


class ServiceLock:
    """An exclusive, non-blocking lock on ``path`` (a database file) for this process's lifetime."""

    def __init__(self, path: str | Path, *, what: str = "database") -> None:
        self.path = Path(path)
        self.what = what
        self.lock_path = Path(f"{self.path}.lock")
        self.holder_path = Path(f"{self.lock_path}.holder")
        self._lock = FileLock(self.lock_path, timeout=0, thread_local=False)

    def acquire(self) -> None:
        """Take the lock or raise :class:`AlreadyRunningError` naming its holder."""
        try:
            self._lock.acquire(timeout=0)
        except Timeout:
            raise AlreadyRunningError(
                f"{self.path}: {self.what} is in use by {self.holder()} (one service per {self.what})"
            ) from None
        except OSError as exc:
            raise AlreadyRunningError(f"{self.lock_path}: cannot create the lock file: {exc.strerror or exc}") from None
        with contextlib.suppress(OSError):
            self.holder_path.write_text(f"pid {os.getpid()} ({' '.join(sys.argv[:1] + sys.argv[1:4])})\n",
                                        encoding="utf-8")  # fmt: skip

    def holder(self) -> str:
        """Who holds the lock, as its holder file says (best effort: it may be mid-write)."""
        try:
            text = self.holder_path.read_text(encoding="utf-8", errors="replace").strip()
        except OSError:
            text = ""
        return text[:200] or "another process"

    def release(self) -> None:
        if self._lock.is_locked:
            with contextlib.suppress(OSError):
                self.holder_path.unlink()
            self._lock.release()

    def __enter__(self) -> ServiceLock:
        self.acquire()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
