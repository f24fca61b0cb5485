"""The JSON the page and the robot exchange: screens going out, choices and touches coming in.

Everything that comes in is validated here, before it reaches the tablet's state: a JSON object
(UTF-8, no NaN/Infinity, bounded nesting) with exactly the expected keys and types. Whether a
content id or an option index exists is the board's business (:mod:`drivers.tablet.board`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from drivers.tablet.http_fields import BadRequest
from mini_hw.devices.tablet import ImageContent, MenuContent, QuestionContent, TabletContent, TextContent, VideoContent

MAX_BODY_BYTES = 4096
"""Largest POST body accepted (a choice or a touch is well under 200 bytes)."""
MAX_CLIENT_CHARS = 64


@dataclass(frozen=True)
class ChoiceRequest:
    content_id: int
    choice: int


@dataclass(frozen=True)
class TouchRequest:
    content_id: int
    x: float
    y: float


def screen_of(content: TabletContent, content_id: int, media_src: str | None) -> dict[str, Any]:
    """The page's description of a screen (``media_src``: the URL of an image's or video's file)."""
    screen: dict[str, Any] = {"content_id": content_id}
    if isinstance(content, ImageContent):
        screen.update(kind="image", src=media_src)
    elif isinstance(content, VideoContent):
        screen.update(kind="video", src=media_src, loop=content.loop)
    elif isinstance(content, TextContent):
        screen.update(kind="text", text=content.text)
    elif isinstance(content, MenuContent):
        screen.update(kind="menu", prompt=content.prompt, options=list(content.options))
    elif isinstance(content, QuestionContent):
        # The right answer stays on the robot: the page has no use for it.
        screen.update(kind="question", question=content.question, options=list(content.options))
    else:
        raise TypeError(f"not a tablet content: {content!r}")
    return screen


def parse_choice(raw: bytes) -> ChoiceRequest:
    body = parse_json_object(raw)
    _check_keys(body, required={"content_id", "choice"}, optional={"client"})
    return ChoiceRequest(_int_field(body, "content_id"), _int_field(body, "choice"))


def parse_touch(raw: bytes) -> TouchRequest:
    body = parse_json_object(raw)
    _check_keys(body, required={"content_id", "x", "y"}, optional={"client"})
    return TouchRequest(_int_field(body, "content_id"), _coord_field(body, "x"), _coord_field(body, "y"))


def parse_json_object(raw: bytes) -> dict[str, Any]:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BadRequest(f"body is not UTF-8: {exc.reason} at byte {exc.start}") from None
    try:
        body = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise BadRequest(f"body is not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise BadRequest("body is not valid JSON: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise BadRequest(f"body is not valid JSON: {exc}"[:200]) from None
    if not isinstance(body, dict):
        raise BadRequest(f"body must be a JSON object, got {type(body).__name__}")
    return body


def _reject_constant(name: str) -> Any:
    raise BadRequest(f"{name} is not a valid JSON number")


def _check_keys(body: dict[str, Any], *, required: set[str], optional: set[str]) -> None:
    missing = sorted(required - body.keys())
    if missing:
        raise BadRequest(f"missing key(s): {', '.join(missing)}")
    unknown = sorted(body.keys() - required - optional)
    if unknown:
        raise BadRequest(f"unknown key(s): {', '.join(k[:40] for k in unknown[:5])}")
    client = body.get("client")
    if client is not None and not (isinstance(client, str) and len(client) <= MAX_CLIENT_CHARS):
        raise BadRequest(f"client must be a string of at most {MAX_CLIENT_CHARS} characters")


def _int_field(body: dict[str, Any], key: str) -> int:
    value = body[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise BadRequest(f"{key} must be an integer, got {type(value).__name__} {_short(value)}")
    return value


def _coord_field(body: dict[str, Any], key: str) -> float:
    value = body[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise BadRequest(f"{key} must be a number, got {type(value).__name__} {_short(value)}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not (math.isfinite(x) and 0.0 <= x <= 1.0):
        raise BadRequest(f"{key} must be in [0, 1] (normalised screen coordinate), got {_short(value)}")
    return x


def _short(value: Any) -> str:
    if isinstance(value, int) and value.bit_length() > 64:
        return "a huge integer"
    return f"{value!r:.40}"
