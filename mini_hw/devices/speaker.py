"""Mini's speaker: text to speech and named sounds, played without blocking the caller."""

from __future__ import annotations

import abc
from dataclasses import dataclass

from mini_hw import telemetry
from mini_hw.device import Device
from mini_hw.devices.checks import check_choice, check_text, type_error
from mini_hw.devices.leds import Leds

DEFAULT_LANGUAGES: tuple[str, ...] = ("es", "en")
"""The languages Mini speaks out of the box (the espeak driver's default voices)."""
MAX_TEXT_CHARS = 2000
"""Longest text ``say()`` takes: about two minutes of speech, well below the OS's argument limit."""


@dataclass(frozen=True)
class SpeakerInfo:
    """What a speaker can do; :meth:`Speaker.say` and :meth:`Speaker.play` refuse anything else.

    A driver's info is final once the device is open (the espeak driver asks espeak-ng for its
    languages and lists its sound directory then).
    """

    languages: tuple[str, ...] = DEFAULT_LANGUAGES
    """Language codes ``say(text, language)`` accepts."""
    default_language: str = DEFAULT_LANGUAGES[0]
    """The language of ``say(text)`` without one."""
    sounds: tuple[str, ...] = ()
    """Names ``play(sound)`` accepts."""
    max_text_chars: int = MAX_TEXT_CHARS

    def __post_init__(self) -> None:
        if self.default_language not in self.languages:
            raise ValueError(f"default language {self.default_language!r} is not among {list(self.languages)}")


class Speaker(Device):
    """Says texts and plays sounds. A new request interrupts whatever is playing."""

    kind = "speaker"

    _mouth_leds: Leds | None = None

    def attach_mouth(self, leds: Leds | None) -> None:
        """Give the speaker the LEDs whose mouth shows the loudness of what it says (the paper's
        vu-meter mouth); ``None`` detaches. Drivers that cannot follow loudness ignore it.
        :class:`~mini_hw.robot.Robot` attaches its LEDs when it is built."""
        if leds is not None and not isinstance(leds, Leds):
            raise type_error(self.name, "the mouth", "a Leds device or None", leds)
        self._mouth_leds = leds

    @property
    def mouth(self) -> Leds | None:
        """The LEDs attached with :meth:`attach_mouth`, if any."""
        return self._mouth_leds

    @property
    @abc.abstractmethod
    def info(self) -> SpeakerInfo:
        """The languages and sounds this speaker has."""

    def say(self, text: str, language: str | None = None) -> None:
        """Speak ``text`` in ``language`` (one of ``info.languages``; None: ``info.default_language``)."""
        self._require_open()
        info = self.info
        text = check_text(self.name, "say() text", text, non_empty=True, max_chars=info.max_text_chars)
        if language is not None:
            language = check_choice(self.name, "language", language, info.languages)
        self._say(text, language)
        if telemetry.SPEAKER.subscribed:
            telemetry.SPEAKER.publish(self.clock.now(), {"say": text, "language": language or ""})

    def play(self, sound: str) -> None:
        """Play the sound called ``sound`` (one of ``info.sounds``)."""
        self._require_open()
        sound = check_choice(self.name, "sound", sound, self.info.sounds)
        self._play(sound)
        if telemetry.SPEAKER.subscribed:
            telemetry.SPEAKER.publish(self.clock.now(), {"play": sound})

    @property
    def is_busy(self) -> bool:
        """True while speech or a sound is playing."""
        self._require_open()
        return self._is_busy()

    def stop(self) -> None:
        """Stop speaking or playing now; does nothing when idle."""
        self._require_open()
        self._stop()
        if telemetry.SPEAKER.subscribed:
            telemetry.SPEAKER.publish(self.clock.now(), {"stop": True})

    @abc.abstractmethod
    def _say(self, text: str, language: str | None) -> None: ...

    @abc.abstractmethod
    def _play(self, sound: str) -> None: ...

    @abc.abstractmethod
    def _is_busy(self) -> bool: ...

    @abc.abstractmethod
    def _stop(self) -> None: ...
