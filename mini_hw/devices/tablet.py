"""The tablet beside Mini: shows images, videos, texts, menus and game questions, and reports the
user's choices and touches."""

from __future__ import annotations

import abc
import enum
from dataclasses import asdict, dataclass, field
from typing import Any

from mini_hw import telemetry
from mini_hw.clock import Clock
from mini_hw.device import Device
from mini_hw.devices.checks import check_bool, check_int, check_text, check_text_sequence, type_error
from mini_hw.errors import InvalidCommandError, NotSupportedError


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


MEDIA_KINDS: tuple[str, ...] = ("image", "video")
DEFAULT_MEDIA_TYPES: dict[str, tuple[str, ...]] = {
    "image": (".png", ".jpg", ".jpeg", ".gif", ".webp", ".svg", ".bmp"),
    "video": (".mp4", ".webm", ".ogv", ".m4v"),
}
"""File name extensions (lower case) a browser shows without plugins, per media kind."""


@dataclass(frozen=True)
class TabletInfo:
    """What a tablet can show; :meth:`Tablet.show` refuses anything else before the driver runs.

    Texts, menus and questions every tablet shows; ``media_types`` says which media kinds
    (``"image"``, ``"video"``) it shows and from which file name extensions (lower case).
    """

    media_types: dict[str, tuple[str, ...]] = field(default_factory=lambda: dict(DEFAULT_MEDIA_TYPES))
    max_options: int = 8
    """Most options a menu or question may have (they must fit on the screen as buttons)."""
    max_text_chars: int = 500
    """Longest text, prompt, question or option."""

    @property
    def media_kinds(self) -> tuple[str, ...]:
        """The media kinds this tablet shows."""
        return tuple(self.media_types)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.media_types) - set(MEDIA_KINDS))
        if unknown:
            raise ValueError(f"unknown media kinds {unknown} (known: {', '.join(MEDIA_KINDS)})")
        if self.max_options < 1 or self.max_text_chars < 1:
            raise ValueError("max_options and max_text_chars must be >= 1")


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

    @property
    @abc.abstractmethod
    def info(self) -> TabletInfo:
        """What this tablet shows (media kinds and types, how many options, how long a text)."""

    def show(self, content: TabletContent) -> int:
        """Show ``content``, replacing what was there; returns its content id."""
        self._require_open()
        checked = self.check_content(content)
        content_id = self._content_id + 1
        self._show(checked, content_id)  # if the driver refuses the content, nothing changes
        self._content_id = content_id
        self._current = checked
        if telemetry.TABLET_SCREEN.subscribed:
            message = {"content_id": content_id, "kind": type(checked).__name__, **asdict(checked)}
            telemetry.TABLET_SCREEN.publish(self.clock.now(), message)
        return content_id

    def check_content(self, content: TabletContent) -> TabletContent:
        """``content`` checked against :attr:`info`, with option lists as tuples and numpy
        values as Python ones; raises the HAL's :class:`InvalidCommandError` (or its
        :class:`InvalidArgumentTypeError`) and :class:`NotSupportedError` for media kinds the
        tablet does not show."""
        info, dev = self.info, self.name

        def text(what: str, value: Any) -> str:
            return check_text(dev, what, value, max_chars=info.max_text_chars)

        def options(what: str, value: Any) -> tuple[str, ...]:
            limits = {"min_items": 1, "max_items": info.max_options, "max_chars": info.max_text_chars}
            return check_text_sequence(dev, what, value, **limits)

        if isinstance(content, ImageContent | VideoContent):
            kind = "image" if isinstance(content, ImageContent) else "video"
            path = self._check_media_path(kind, content.path)
            if isinstance(content, ImageContent):
                return ImageContent(path)
            return VideoContent(path, check_bool(dev, "VideoContent.loop", content.loop))
        if isinstance(content, TextContent):
            return TextContent(text("TextContent.text", content.text))
        if isinstance(content, MenuContent):
            return MenuContent(
                text("MenuContent.prompt", content.prompt), options("MenuContent.options", content.options)
            )
        if isinstance(content, QuestionContent):
            question = text("QuestionContent.question", content.question)
            choices = options("QuestionContent.options", content.options)
            correct = content.correct
            if correct is not None:
                correct = check_int(dev, "QuestionContent.correct", correct)
                if not 0 <= correct < len(choices):
                    raise InvalidCommandError(
                        dev, f"correct answer index {correct} is not among {len(choices)} options"
                    )
            return QuestionContent(question, choices, correct)
        raise type_error(dev, "content", "a tablet content (ImageContent, VideoContent, TextContent...)", content)

    def _check_media_path(self, kind: str, path: Any) -> str:
        types = self.info.media_types.get(kind)
        if types is None:
            shown = ", ".join(self.info.media_kinds) or "no media"
            raise NotSupportedError(self.name, f"this tablet shows no {kind}s (media it shows: {shown})")
        path = check_text(self.name, f"media path of the {kind}", path, non_empty=True)
        dot = path.rfind(".")
        suffix = path[dot:].lower() if dot > path.rfind("/") else ""
        if suffix not in types:
            raise InvalidCommandError(
                self.name, f"media path {path!r}: this tablet shows {kind}s of the types {', '.join(types)}"
            )
        return path

    def show_image(self, path: str) -> int:
        return self.show(ImageContent(path))

    def show_video(self, path: str, loop: bool = False) -> int:
        return self.show(VideoContent(path, loop))

    def show_text(self, text: str) -> int:
        return self.show(TextContent(text))

    def show_menu(self, prompt: str, options: list[str] | tuple[str, ...]) -> int:
        return self.show(MenuContent(prompt, options))  # type: ignore[arg-type]  # show() checks and converts

    def show_question(self, question: str, options: list[str] | tuple[str, ...], correct: int | None = None) -> int:
        return self.show(QuestionContent(question, options, correct))  # type: ignore[arg-type]

    def clear(self) -> None:
        """Blank the screen (what :attr:`current` then says: None)."""
        self._require_open()
        self._clear()
        self._current = None
        if telemetry.TABLET_SCREEN.subscribed:
            telemetry.TABLET_SCREEN.publish(self.clock.now(), {"content_id": self._content_id, "kind": "clear"})

    def poll_events(self) -> list[TabletEvent]:
        """Choices and touches since the last poll, oldest first. Never blocks."""
        self._require_open()
        events = self._poll_events()
        if events and telemetry.TABLET_EVENT.subscribed:
            now = self.clock.now()
            for e in events:
                telemetry.TABLET_EVENT.publish(now, {**asdict(e), "kind": e.kind.value})
        return events

    @abc.abstractmethod
    def _show(self, content: TabletContent, content_id: int) -> None: ...

    @abc.abstractmethod
    def _clear(self) -> None: ...

    @abc.abstractmethod
    def _poll_events(self) -> list[TabletEvent]: ...
