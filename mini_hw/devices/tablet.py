"""The tablet beside Mini: shows images, videos, texts, menus and game questions, and reports the
user's choices and touches."""

from __future__ import annotations

import abc
import enum
from dataclasses import dataclass
from typing import Any

from mini_hw.clock import Clock
from mini_hw.device import Device
from mini_hw.errors import InvalidCommandError


@dataclass(frozen=True)
class ImageContent:
    path: str


@dataclass(frozen=True)
class VideoContent:
    path: str
    loop: bool = False


@dataclass(frozen=True)
class TextContent:
    text: str


@dataclass(frozen=True)
class MenuContent:
    """A list of options; the user picks one (reported as a CHOICE event with its index)."""

    prompt: str
    options: tuple[str, ...]


@dataclass(frozen=True)
class QuestionContent:
    """A game question with answer options; ``correct`` is the index of the right answer, if any."""

    question: str
    options: tuple[str, ...]
    correct: int | None = None


TabletContent = ImageContent | VideoContent | TextContent | MenuContent | QuestionContent


class TabletEventKind(enum.StrEnum):
    CHOICE = "choice"
    """The user picked an option of the shown menu or question."""
    TOUCH = "touch"
    """The user touched the screen outside any option; ``x``, ``y`` in [0, 1]."""


@dataclass(frozen=True)
class TabletEvent:
    """Something the user did on the tablet.

    ``content_id`` identifies the screen the event belongs to (the value :meth:`Tablet.show`
    returned), so a late answer to an old question can be told apart.
    """

    kind: TabletEventKind
    timestamp: float
    content_id: int
    choice: int | None = None
    choice_text: str | None = None
    x: float | None = None
    y: float | None = None


class Tablet(Device):
    """A touch screen for content and answers."""

    kind = "tablet"

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._current: TabletContent | None = None
        self._content_id = 0

    @property
    def current(self) -> TabletContent | None:
        """What the tablet shows now (None when blank)."""
        return self._current

    @property
    def content_id(self) -> int:
        """The id of what is shown now (0 before anything was shown)."""
        return self._content_id

    def show(self, content: TabletContent) -> int:
        """Show ``content``, replacing what was there; returns its content id."""
        self._require_open()
        if isinstance(content, MenuContent | QuestionContent):
            if not content.options:
                raise InvalidCommandError(self.name, "a menu or question needs at least one option")
            correct = content.correct if isinstance(content, QuestionContent) else None
            if correct is not None and not 0 <= correct < len(content.options):
                raise InvalidCommandError(
                    self.name, f"correct answer index {correct} is not among {len(content.options)} options"
                )
        content_id = self._content_id + 1
        self._show(content, content_id)  # if the driver refuses the content, nothing changes
        self._content_id = content_id
        self._current = content
        return content_id

    def show_image(self, path: str) -> int:
        return self.show(ImageContent(path))

    def show_video(self, path: str, loop: bool = False) -> int:
        return self.show(VideoContent(path, loop))

    def show_text(self, text: str) -> int:
        return self.show(TextContent(text))

    def show_menu(self, prompt: str, options: list[str] | tuple[str, ...]) -> int:
        return self.show(MenuContent(prompt, tuple(options)))

    def show_question(self, question: str, options: list[str] | tuple[str, ...], correct: int | None = None) -> int:
        return self.show(QuestionContent(question, tuple(options), correct))

    def clear(self) -> None:
        """Blank the screen."""
        self._require_open()
        self._clear()
        self._current = None

    def poll_events(self) -> list[TabletEvent]:
        """Choices and touches since the last poll, oldest first. Never blocks."""
        self._require_open()
        return self._poll_events()

    @abc.abstractmethod
    def _show(self, content: TabletContent, content_id: int) -> None: ...

    @abc.abstractmethod
    def _clear(self) -> None: ...

    @abc.abstractmethod
    def _poll_events(self) -> list[TabletEvent]: ...
