"""Fake tablet: records what is shown; the test (or the simulated user) answers with ``choose``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated

from hal_fakes.base import FakeDevice
from hal_fakes.faults import FakeParams
from mini_hw.devices.checks import check_int, check_number
from mini_hw.devices.tablet import (
    DEFAULT_MEDIA_TYPES,
    MenuContent,
    QuestionContent,
    Tablet,
    TabletContent,
    TabletEvent,
    TabletEventKind,
    TabletInfo,
)
from mini_hw.errors import InvalidCommandError
from mini_hw.events import EventQueue
from mini_hw.params import Between


@dataclass(frozen=True)
class FakeTabletParams(FakeParams):
    """What the fake shows, declared as a real tablet's info declares it (same defaults as the
    web tablet). The fake has no files: any path with a listed extension is shown."""

    media_types: dict[str, tuple[str, ...]] = field(default_factory=lambda: dict(DEFAULT_MEDIA_TYPES))
    max_options: Annotated[int, Between(1, 64)] = 8
    max_text_chars: Annotated[int, Between(1, 100_000)] = 500

    def __post_init__(self) -> None:
        self.to_info()  # raises ValueError for values no tablet could have

    def to_info(self) -> TabletInfo:
        return TabletInfo(dict(self.media_types), self.max_options, self.max_text_chars)


@dataclass(frozen=True)
class Shown:
    """One screen the tablet showed: clock time, content id, content."""

    t: float
    content_id: int
    content: TabletContent


class FakeTablet(FakeDevice, Tablet):
    Params = FakeTabletParams

    def __init__(self, params: FakeTabletParams | None = None, **kwargs: object) -> None:
        super().__init__(params, **kwargs)  # type: ignore[arg-type]
        self._info = self.params.to_info()

    @property
    def info(self) -> TabletInfo:
        return self._info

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
        index = check_int(self.name, "option index", index)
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
        x = check_number(self.name, "touch x", x, 0.0, 1.0)
        y = check_number(self.name, "touch y", y, 0.0, 1.0)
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
