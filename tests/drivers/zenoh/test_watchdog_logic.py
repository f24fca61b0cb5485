"""The watchdog's bookkeeping, without a network: who counts as driving, when the robot is made safe."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import zenoh
from hypothesis import given
from hypothesis import strategies as st

from drivers.zenoh.keys import client_key
from drivers.zenoh.secret import SECRET, SecretError, check_secret
from drivers.zenoh.watchdog import ClientWatchdog


@dataclass
class Token:
    key_expr: str
    kind: zenoh.SampleKind


class Recorder:
    def __init__(self) -> None:
        self.reasons: list[str] = []
        self.done = threading.Event()

    def __call__(self, reason: str) -> None:
        self.reasons.append(reason)
        self.done.set()


def _watchdog() -> tuple[ClientWatchdog, Recorder]:
    recorder = Recorder()
    return ClientWatchdog("r", recorder), recorder


def _token(dog: ClientWatchdog, client: str, present: bool) -> None:
    kind = zenoh.SampleKind.PUT if present else zenoh.SampleKind.DELETE
    dog._on_token(Token(client_key("r", client), kind))  # type: ignore[arg-type]


def _settle(dog: ClientWatchdog) -> None:
    dog.join(10.0)


def test_the_last_driving_client_going_makes_the_robot_safe_once() -> None:
    dog, made_safe = _watchdog()
    for client in ("a", "b"):
        _token(dog, client, True)
        dog.commanded("servos", "move", zenoh.ZBytes(client.encode()))
    _token(dog, "a", False)
    _settle(dog)
    assert made_safe.reasons == []  # b still drives
    _token(dog, "b", False)
    _settle(dog)
    assert made_safe.reasons == ["driving client b vanished"]
    assert dog.status()["safe_stops"] == 1 and dog.status()["driving"] == 0


def test_readers_and_sensors_do_not_drive() -> None:
    dog, made_safe = _watchdog()
    _token(dog, "reader", True)
    dog.commanded("servos", "positions", zenoh.ZBytes(b"reader"))
    dog.commanded("camera", "describe", zenoh.ZBytes(b"reader"))
    dog.commanded("touch", "flush", zenoh.ZBytes(b"reader"))
    dog.commanded("leds", "set_mouth", None)  # a raw client without an id
    assert dog.status()["driving"] == 0
    _token(dog, "reader", False)
    _settle(dog)
    assert made_safe.reasons == []


@given(st.binary(max_size=80))
def test_any_attachment_is_either_a_client_id_or_ignored(attachment: bytes) -> None:
    dog, _ = _watchdog()
    dog.commanded("leds", "set_mouth", zenoh.ZBytes(attachment))
    assert dog.status()["driving"] in (0, 1)


def test_a_token_of_another_key_is_ignored() -> None:
    dog, made_safe = _watchdog()
    dog._on_token(Token("mini/r/clients/a/extra", zenoh.SampleKind.DELETE))  # type: ignore[arg-type]
    dog._on_token(Token("mini/r", zenoh.SampleKind.DELETE))  # type: ignore[arg-type]
    assert dog.status()["clients"] == 0 and made_safe.reasons == []


@given(st.text(max_size=300) | st.from_regex(r"[A-Za-z0-9_.=-]{16,40}\n?", fullmatch=True))
def test_a_secret_is_accepted_exactly_when_it_matches_the_documented_alphabet(text: str) -> None:
    try:
        assert check_secret(text) == text and SECRET.fullmatch(text)
    except SecretError as exc:
        assert not SECRET.fullmatch(text) and "16-256 characters" in str(exc)


