"""Debouncing of the board's raw pad states into touch and release events.

Pure logic, no I/O and no clock of its own (times are passed in), so it is property-tested with
Hypothesis and reused by anything that turns sampled binary states into events.
"""

from __future__ import annotations

from collections.abc import Sequence

from mini_hw.devices.touch import TouchEvent


class PadDebouncer:
    """A pad changes state only after the new raw state has held for ``debounce_s``.

    The event's timestamp is when the new state *began* (the first sample showing it), not when it
    was confirmed, so the debounce delay does not bias reaction times measured from events. A raw
    state that flips back before ``debounce_s`` (a glitch, a brush of the hand) gives no event.
    """

    def __init__(self, pads: Sequence[str], debounce_s: float) -> None:
        if debounce_s < 0:
            raise ValueError(f"debounce_s must be >= 0, got {debounce_s}")
        self.pads = tuple(pads)
        self.debounce_s = debounce_s
        self.stable: dict[str, bool] = {p: False for p in self.pads}
        self._candidate: dict[str, tuple[bool, float]] = {}
        self._last_t = float("-inf")

    def reset(self, mask: int = 0) -> None:
        """Forget pending changes and take ``mask`` as the current stable state (no events)."""
        self.stable = {p: bool(mask >> i & 1) for i, p in enumerate(self.pads)}
        self._candidate.clear()

    def update(self, mask: int, t: float) -> list[TouchEvent]:
        """A raw sample: bit ``i`` of ``mask`` is pad ``i``; ``t`` its time. Returns confirmed events.

        Samples older than the newest one seen are ignored (frames can be reordered by a bus
        gateway; a stale sample must not undo a newer one).
        """
        if t < self._last_t:
            return []
        self._last_t = t
        for i, pad in enumerate(self.pads):
            raw = bool(mask >> i & 1)
            if raw == self.stable[pad]:
                self._candidate.pop(pad, None)
            elif pad not in self._candidate or self._candidate[pad][0] != raw:
                self._candidate[pad] = (raw, t)
        return self.tick(t)

    def tick(self, now: float) -> list[TouchEvent]:
        """Confirm every pending change that has held until ``now``."""
        events = []
        for pad, (state, since) in list(self._candidate.items()):
            if now - since >= self.debounce_s:
                self.stable[pad] = state
                del self._candidate[pad]
                events.append(TouchEvent(pad, state, since))
        events.sort(key=lambda e: e.timestamp)
        return events
