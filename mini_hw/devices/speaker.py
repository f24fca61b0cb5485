"""Mini's speaker: text to speech and named sounds, played without blocking the caller."""

from __future__ import annotations

import abc

from mini_hw.device import Device
from mini_hw.devices.leds import Leds
from mini_hw.errors import InvalidCommandError


class Speaker(Device):
    """Says texts and plays sounds. A new request interrupts whatever is playing."""

    kind = "speaker"

    _mouth_leds: Leds | None = None

    def attach_mouth(self, leds: Leds | None) -> None:
        """Give the speaker the LEDs whose mouth shows the loudness of what it says (the paper's
        vu-meter mouth); ``None`` detaches. Drivers that cannot follow loudness ignore it.
        :class:`~mini_hw.robot.Robot` attaches its LEDs when it is built."""
        self._mouth_leds = leds

    @property
    def mouth(self) -> Leds | None:
        """The LEDs attached with :meth:`attach_mouth`, if any."""
        return self._mouth_leds

    def say(self, text: str, language: str | None = None) -> None:
        """Speak ``text`` (language code such as ``"es"`` or ``"en"``; None: the configured one)."""
        self._require_open()
        if not isinstance(text, str) or not text.strip():
            raise InvalidCommandError(self.name, "say() needs a non-empty text")
        self._say(text, language)

    def play(self, sound: str) -> None:
        """Play the sound called ``sound`` (a name the driver knows, or a file path)."""
        self._require_open()
        if not isinstance(sound, str) or not sound.strip():
            raise InvalidCommandError(self.name, "play() needs a sound name")
        self._play(sound)

    @property
    def is_busy(self) -> bool:
        """True while speech or a sound is playing."""
        self._require_open()
        return self._is_busy()

    def stop(self) -> None:
        """Stop speaking or playing now; does nothing when idle."""
        self._require_open()
        self._stop()

    @abc.abstractmethod
    def _say(self, text: str, language: str | None) -> None: ...

    @abc.abstractmethod
    def _play(self, sound: str) -> None: ...

    @abc.abstractmethod
    def _is_busy(self) -> bool: ...

    @abc.abstractmethod
    def _stop(self) -> None: ...
