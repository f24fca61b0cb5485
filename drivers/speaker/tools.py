"""What the espeak speaker finds on the machine at open: the audio player, the voices, the languages.

Each check runs the real program once and turns what is missing into a
:class:`~mini_hw.errors.DeviceInitError` that says what to install, so ``open()`` fails with the
reason instead of a silent speaker.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

from drivers.speaker.params import DEFAULT_PLAYERS
from mini_hw.errors import DeviceInitError


def find_player(configured: Sequence[str] | None, device: str) -> list[str]:
    """The player command (``{file}`` marks the WAV): the configured one, else the first of
    :data:`DEFAULT_PLAYERS` on PATH."""
    candidates = [tuple(configured)] if configured else list(DEFAULT_PLAYERS)
    for argv in candidates:
        if shutil.which(argv[0]):
            cmd = list(argv)
            if not any("{file}" in a for a in cmd):
                cmd.append("{file}")
            return cmd
    if configured:
        raise DeviceInitError(device, f"audio player {configured[0]!r} not found on PATH")
    raise DeviceInitError(
        device, "no audio player found (paplay, aplay or play): install alsa-utils, pulseaudio-utils or sox"
    )


def check_voice(espeak: str, workdir: Path, language: str, voice: str, device: str) -> None:
    """Synthesise one sound with ``voice``; a voice espeak-ng lacks is a :class:`DeviceInitError`."""
    out = workdir / "voice-check.wav"
    result = subprocess.run(
        [espeak, "-v", voice, "-w", str(out), "--", "a"], capture_output=True, timeout=10, check=False
    )
    if result.returncode != 0:
        detail = result.stderr.decode(errors="replace").strip().splitlines()
        raise DeviceInitError(
            device,
            f"espeak-ng has no voice {voice!r} for language {language!r}"
            f" ({detail[-1] if detail else f'exit {result.returncode}'}); see espeak-ng --voices",
        )


def espeak_languages(espeak: str, device: str) -> set[str]:
    """The language codes espeak-ng has a voice for (second column of ``--voices``)."""
    try:
        result = subprocess.run([espeak, "--voices"], capture_output=True, timeout=10, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise DeviceInitError(device, f"cannot list espeak-ng's voices: {exc}") from exc
    if result.returncode != 0:
        raise DeviceInitError(device, f"espeak-ng --voices exited with {result.returncode}")
    lines = result.stdout.decode(errors="replace").splitlines()[1:]
    return {fields[1] for fields in (line.split() for line in lines) if len(fields) >= 2}
