"""The body board's millisecond clock, mapped onto the robot's clock."""

from __future__ import annotations

from collections import deque

from drivers.bodyboard.protocol import BOARD_TIME_WRAP_MS

REBOOT_JUMP_MS = 1000
"""A board clock going back by more than this (and not wrapping) means the board rebooted."""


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
