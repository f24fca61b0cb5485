"""Matching the body board's ``LED_ACK`` frames to the commands that wait for them.

Every LED command carries an 8-bit sequence number that the board echoes in its acknowledgement.
A caller that waits registers its sequence with :meth:`PendingAcks.expect`; commands sent from the
reader thread (which must never wait for an ack it would itself have to read) are registered as
fire-and-forget, so their acks are not counted as unmatched.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from drivers.bodyboard.protocol import LedAck


class PendingAcks:
    """Sequences waiting for an ack, under the link's lock (``lock``)."""

    def __init__(self, lock: threading.RLock) -> None:
        self._cond = threading.Condition(lock)
        self._pending: dict[int, tuple[int, LedAck | None]] = {}
        self._fire_and_forget: set[int] = set()

    def expect(self, seq: int, frame_id: int) -> None:
        with self._cond:
            self._pending[seq] = (frame_id, None)

    def fire_and_forget(self, seq: int) -> None:
        with self._cond:
            self._fire_and_forget.add(seq)

    def on_ack(self, ack: LedAck) -> bool:
        """Record ``ack`` and wake its waiter; False when no command expects it (counted by the link)."""
        with self._cond:
            if ack.seq in self._fire_and_forget:
                self._fire_and_forget.discard(ack.seq)
                return True
            entry = self._pending.get(ack.seq)
            if entry is None or entry[0] != ack.acked_id:
                return False
            self._pending[ack.seq] = (entry[0], ack)
            self._cond.notify_all()
            return True

    def wait(self, seq: int, timeout: float, failed: Callable[[], bool]) -> LedAck | None:
        """The ack of ``seq``, or None after ``timeout`` s (a real wait: it measures the bus) or
        as soon as ``failed()`` says the reader is gone. The sequence is forgotten either way."""
        try:
            with self._cond:
                self._cond.wait_for(lambda: self._answered(seq) or failed(), timeout=timeout)
                entry = self._pending.get(seq)
            return entry[1] if entry else None
        finally:
            self.forget(seq)

    def _answered(self, seq: int) -> bool:
        entry = self._pending.get(seq)
        return entry is None or entry[1] is not None

    def forget(self, seq: int) -> None:
        with self._cond:
            self._pending.pop(seq, None)

    def wake_all(self, *, clear: bool = False) -> None:
        """Wake every waiter (the reader failed, or the link closed: ``clear`` drops them)."""
        with self._cond:
            if clear:
                self._pending.clear()
            self._cond.notify_all()
