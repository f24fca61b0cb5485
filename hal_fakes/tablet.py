"""Fake tablet: records what is shown; the test (or the simulated user) answers with ``choose``."""

from __future__ import annotations

from dataclasses import dataclass

from hal_fakes.base import FakeDevice
from hal_fakes.faults import FakeParams
from mini_hw.devices.tablet import (
    MenuContent,
    QuestionContent,
    Tablet,
    TabletContent,
    TabletEvent,
    TabletEventKind,
)
from mini_hw.errors import InvalidCommandError
from mini_hw.events import EventQueue


@dataclass(frozen=True)
class Shown:
    """One screen the tablet showed: clock time, content id, content."""

    t: float
    content_id: int
    content: TabletContent


class FakeTablet(FakeDevice, Tablet):
    Params = FakeParams

    def _open(self) -> None:
        super()._open()
        self.history: list[Shown] = []
        self._events: EventQueue[TabletEvent] = EventQueue()

    # -- what the user does ----------------------------------------------------------------
    def choose(self, index: int) -> None:
        """The user taps option ``index`` of the menu or question on screen."""
        self._require_open()
        content = self.current
        if not isinstance(content, MenuContent | QuestionContent):
            raise InvalidCommandError(self.name, f"nothing to choose from: the tablet shows {content!r}")
        if not 0 <= index < len(content.options):
            raise InvalidCommandError(self.name, f"option {index} does not exist ({len(content.options)} options)")
        if self.frozen:
            return
        self._events.put(
            TabletEvent(TabletEventKind.CHOICE, self.clock.now(), self.content_id, index, content.options[index])
        )

    def touch_at(self, x: float, y: float) -> None:
        """The user touches the screen at normalised coordinates (0-1, origin top-left)."""
        self._require_open()
        if not (0.0 <= x <= 1.0 and 0.0 <= y <= 1.0):
            raise InvalidCommandError(self.name, f"touch ({x}, {y}) is outside the screen [0, 1] x [0, 1]")
        if self.frozen:
            return
        self._events.put(TabletEvent(TabletEventKind.TOUCH, self.clock.now(), self.content_id, x=x, y=y))

    # -- the interface ---------------------------------------------------------------------
    def _show(self, content: TabletContent, content_id: int) -> None:
        self._record("show", content=content, content_id=content_id)
        self.history.append(Shown(self.clock.now(), content_id, content))

    def _clear(self) -> None:
        self._record("clear")

    def _poll_events(self) -> list[TabletEvent]:
        self._check_fault("poll_events")
        return self._events.drain()
