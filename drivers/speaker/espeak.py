"""Speaker driver ``"espeak"``: espeak-ng speech and sound files through the system's player.

``say(text)`` synthesises a WAV with ``espeak-ng -w`` (voice chosen per language from the config)
and plays it with the configured player (``aplay``, ``paplay`` or sox's ``play``; the first found
when none is configured). Everything runs in a :class:`~mini_hw.worker.BackgroundWorker`: ``say``
and ``play`` return at once, ``is_busy`` tells whether something is still being synthesised or
played, ``stop`` kills the processes. A new request interrupts the current one.

While it plays a WAV, the worker sets the attached mouth LEDs (see
:meth:`~mini_hw.devices.speaker.Speaker.attach_mouth`) to the loudness of the audio at that moment:
the envelope is computed from the file before playback (RMS per frame, mapped onto the 8 mouth
LEDs over ``mouth_range_db`` below the file's loudest frame), and followed on the robot clock.

Capabilities (:attr:`EspeakSpeaker.info`): the languages are the configured ``voices`` plus every
language espeak-ng lists (``espeak-ng --voices``, asked at open; those speak with espeak-ng's own
voice of that name); the sounds are the configured names plus every audio file of ``sounds_dir``
(by file name). The HAL's :meth:`~mini_hw.devices.speaker.Speaker.say` and ``play`` refuse
anything else before this driver runs.

``open()`` fails with a :class:`~mini_hw.errors.DeviceInitError` that says what is missing when
espeak-ng, a configured voice, the player or the audio device is not there; it never falls back to
something silent.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import tempfile
import threading
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drivers.audio.wav import WavError, read_wav, write_wav
from drivers.speaker.mouth import mouth_track
from drivers.speaker.params import BUILTIN_SOUNDS, SOUND_SUFFIXES, EspeakParams
from drivers.speaker.tools import check_voice, espeak_languages, find_player
from mini_hw.clock import Clock
from mini_hw.device import DeviceHealth
from mini_hw.devices.speaker import Speaker, SpeakerInfo
from mini_hw.errors import DeviceInitError, DeviceOperationError, HalError, InvalidCommandError
from mini_hw.worker import BackgroundWorker


@dataclass
class _Job:
    gen: int
    kind: str
    what: str
    wav: Path | None = None
    language: str = ""
    proc: subprocess.Popen[bytes] | None = None
    stage: str = "synth"
    started: float = 0.0
    track: list[int] = field(default_factory=list)
    stderr_path: Path | None = None


class EspeakSpeaker(Speaker):
    """Driver ``"espeak"`` for the speaker slot (see the module docstring)."""

    Params = EspeakParams

    def __init__(self, params: Any = None, *, clock: Clock | None = None, name: str | None = None):
        super().__init__(params, clock=clock, name=name)
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._gen = 0
        self._wanted: _Job | None = None
        self._job: _Job | None = None
        self._busy = False
        self._worker: BackgroundWorker | None = None
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._mouth_level = 0
        self._mouth_failed = False
        self.last_track: list[int] = []
        """The mouth levels computed for the last WAV played (one per 1/mouth_fps)."""
        self.history: deque[tuple[float, str, str]] = deque(maxlen=1000)
        """(clock time, "say"|"play", text or file) of the last 1000 requests that started playing."""
        p = self.params
        self._info = SpeakerInfo(tuple(sorted(p.voices)), p.language, tuple(sorted(self._named_sounds())))

    @property
    def info(self) -> SpeakerInfo:
        """Before open: the configured voices and sounds. From open on: also every language
        espeak-ng lists (``espeak-ng --voices``) and every audio file in ``sounds_dir``."""
        return self._info

    # -- lifecycle ---------------------------------------------------------------------------
    def _open(self) -> None:
        p = self.params
        espeak = shutil.which(p.espeak)
        if espeak is None:
            raise DeviceInitError(
                self.name, f"{p.espeak!r} not found: install espeak-ng (Debian: apt install espeak-ng)"
            )
        self._espeak = espeak
        self._player = find_player(self.params.player, self.name)
        self._tmp = tempfile.TemporaryDirectory(prefix="mini-speaker-")
        try:
            for language, voice in p.voices.items():
                check_voice(self._espeak, Path(self._tmp.name), language, voice, self.name)
            languages = sorted(set(p.voices) | espeak_languages(self._espeak, self.name))
            self._info = SpeakerInfo(tuple(languages), p.language, self._find_sounds())
            if p.check_device:
                self._check_device()
        except BaseException:
            self._tmp.cleanup()
            self._tmp = None
            raise
        self._gen, self._wanted, self._job, self._busy = 0, None, None, False
        self._mouth_failed = False
        self._worker = BackgroundWorker(self.name, self._step, on_error=self._on_worker_error)
        self._worker.start()

    def _find_sounds(self) -> tuple[str, ...]:
        """The configured sound names (each file must exist) and the audio files of ``sounds_dir``."""
        folder = Path(self.params.sounds_dir)
        if not folder.is_dir():
            raise DeviceInitError(self.name, f"sounds_dir {self.params.sounds_dir!r} is not a directory")
        for sound in self.params.sounds:
            try:
                self.resolve_sound(sound)
            except InvalidCommandError as exc:
                raise DeviceInitError(self.name, exc.message) from None
        files = {f.name for f in folder.iterdir() if f.suffix.lower() in SOUND_SUFFIXES and f.is_file()}
        return tuple(sorted(files | set(self._named_sounds())))

    def _named_sounds(self) -> dict[str, str]:
        """Sound name -> file: the built-in sounds, then the configured ones (which win)."""
        return {**{k: str(v) for k, v in BUILTIN_SOUNDS.items()}, **self.params.sounds}

    def _check_device(self) -> None:
        assert self._tmp is not None
        silence = Path(self._tmp.name) / "device-check.wav"
        write_wav(silence, np.zeros(800, dtype=np.int16), 16000)
        cmd = self._command(silence)
        try:
            result = subprocess.run(cmd, capture_output=True, timeout=5, check=False)
        except subprocess.TimeoutExpired:
            raise DeviceInitError(self.name, f"the audio player {cmd[0]!r} hung on 50 ms of silence") from None
        except OSError as exc:
            raise DeviceInitError(self.name, f"cannot run the audio player {cmd[0]!r}: {exc}") from exc
        if result.returncode != 0:
            lines = (result.stderr or result.stdout).decode(errors="replace").strip().splitlines()
            raise DeviceInitError(
                self.name,
                f"no usable audio output device: {cmd[0]} exited with {result.returncode}"
                f" ({lines[-1] if lines else 'no message'})",
            )

    def _close(self) -> None:
        with self._lock:
            self._gen += 1
            self._wanted = None
            self._busy = False
        worker, self._worker = self._worker, None
        self._wake.set()
        if worker is not None:
            worker.stop()
        job, self._job = self._job, None
        if job is not None:
            self._kill(job)
        self._set_mouth(0)
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    # -- requests (caller's thread) ----------------------------------------------------------
    def _require_worker(self) -> None:
        worker = self._worker
        if worker is not None:
            worker.raise_if_failed()

    def _submit(self, kind: str, what: str, wav: Path | None = None, language: str = "") -> None:
        self._require_worker()
        with self._lock:
            self._gen += 1
            self._wanted = _Job(self._gen, kind, what, wav, language)
            self._busy = True
        self._wake.set()

    def _say(self, text: str, language: str | None) -> None:
        self._submit("say", text, language=language or self.params.language)

    def resolve_sound(self, sound: str) -> Path:
        """The file of a named sound or a path; raises :class:`InvalidCommandError` if none exists."""
        name = self._named_sounds().get(sound, sound)
        path = Path(name)
        if not path.is_absolute():
            path = Path(self.params.sounds_dir) / path
        if not path.is_file():
            known = ", ".join(sorted(self._named_sounds()))
            raise InvalidCommandError(
                self.name, f"unknown sound {sound!r}: no file {str(path)!r} (named sounds: {known})"
            )
        return path

    def _play(self, sound: str) -> None:
        self._submit("play", sound, self.resolve_sound(sound))

    def _is_busy(self) -> bool:
        self._require_worker()
        with self._lock:
            return self._busy

    def _stop(self) -> None:
        self._require_worker()
        with self._lock:
            self._gen += 1
            self._wanted = None
            self._busy = False
            job = self._job
        if job is not None:
            self._kill(job)
        self._wake.set()

    # -- the worker --------------------------------------------------------------------------
    def _step(self) -> None:
        with self._lock:
            wanted, self._wanted = self._wanted, None
            gen = self._gen
        job = self._job
        if wanted is not None or (job is not None and job.gen != gen):
            if job is not None:
                self._kill(job)
                self._stderr_of(job)  # removes the file
                self._finish(job)
                job = None
            if wanted is not None and wanted.gen == gen:
                self._job = job = self._start(wanted)
        if job is not None:
            self._advance(job)
        busy = self._job is not None
        self._wake.wait(1.0 / self.params.mouth_fps if busy else 0.05)
        self._wake.clear()

    def _start(self, job: _Job) -> _Job | None:
        assert self._tmp is not None
        if job.kind == "say":
            job.wav = Path(self._tmp.name) / f"say-{job.gen}.wav"
            language = job.language or self.params.language
            lang_voice = self.params.voices.get(language, language)  # espeak-ng's own voice otherwise
            cmd = [
                self._espeak,
                "-v",
                lang_voice,
                "-s",
                str(self.params.speed_wpm),
                "-p",
                str(self.params.pitch),
                "-a",
                str(self.params.amplitude),
                "-w",
                str(job.wav),
                "--",
                job.what,
            ]
            job.proc = self._spawn(cmd, job)
            job.stage = "synth"
            job.started = self.clock.now()
        else:
            self._begin_playback(job)
        return job if job.proc is not None else None

    def _spawn(self, cmd: list[str], job: _Job) -> subprocess.Popen[bytes] | None:
        # stderr goes to a file, not a pipe: a chatty player can never block on a full pipe, and
        # stop() may kill the process from another thread without racing a reader.
        assert self._tmp is not None
        job.stderr_path = Path(self._tmp.name) / f"stderr-{job.gen}-{job.stage}.txt"
        try:
            with open(job.stderr_path, "wb") as err:
                return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)
        except OSError as exc:
            self._fail(job, f"cannot run {cmd[0]!r}: {exc}")
            return None

    def _begin_playback(self, job: _Job) -> None:
        assert job.wav is not None
        job.track = []
        if self.params.mouth and self.mouth is not None:
            try:
                samples, rate = read_wav(job.wav)
                job.track = mouth_track(samples, rate, self.params.mouth_fps, self.params.mouth_range_db)
            except WavError:
                job.track = []  # not a WAV (an .ogg sound...): it plays, the mouth stays still
        self.last_track = job.track
        job.stage = "play"
        job.proc = self._spawn(self._command(job.wav), job)
        job.started = self.clock.now()
        if job.proc is not None:
            self.history.append((job.started, job.kind, job.what))

    def _advance(self, job: _Job) -> None:
        proc = job.proc
        assert proc is not None
        rc = proc.poll()
        if rc is None:
            if job.stage == "synth" and self.clock.now() - job.started > self.params.synth_timeout_s:
                self._kill(job)
                self._fail(job, f"espeak-ng took more than {self.params.synth_timeout_s:g} s")
                self._finish(job)
            elif job.stage == "play" and job.track:
                i = int((self.clock.now() - job.started) * self.params.mouth_fps)
                self._set_mouth(job.track[i] if 0 <= i < len(job.track) else 0)
            return
        stderr = self._stderr_of(job)
        with self._lock:
            superseded = job.gen != self._gen
        if superseded:  # stopped or replaced: killed on purpose, not a failure
            self._finish(job)
        elif rc != 0:
            what = "espeak-ng" if job.stage == "synth" else "the audio player"
            self._fail(job, f"{what} exited with {rc}" + (f": {stderr.splitlines()[-1]}" if stderr else ""))
            self._finish(job)
        elif job.stage == "synth":
            self._begin_playback(job)
            if job.proc is None:
                self._finish(job)
        else:
            self._finish(job)

    def _finish(self, job: _Job) -> None:
        self._set_mouth(0)
        if self._job is job:
            self._job = None
        with self._lock:
            if job.gen == self._gen and self._wanted is None:
                self._busy = False
        if job.wav is not None and job.kind == "say":
            with contextlib.suppress(OSError):
                os.unlink(job.wav)

    def _fail(self, job: _Job, message: str) -> None:
        self._report_fault(DeviceOperationError(self.name, f"{job.kind}({job.what[:40]!r}): {message}"))

    def _kill(self, job: _Job) -> None:
        """Kill the job's process (safe from any thread: only signals and waits)."""
        proc = job.proc
        if proc is not None and proc.poll() is None:
            with contextlib.suppress(OSError):
                proc.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(1.0)

    @staticmethod
    def _stderr_of(job: _Job) -> str:
        path = job.stderr_path
        if path is None:
            return ""
        try:
            return path.read_bytes().decode(errors="replace").strip()
        except OSError:
            return ""
        finally:
            with contextlib.suppress(OSError):
                path.unlink()

    def _command(self, wav: Path) -> list[str]:
        return [a.replace("{file}", str(wav)) for a in self._player]

    def _set_mouth(self, level: int) -> None:
        """Show ``level`` on the attached mouth (only changes are sent: the bus is not flooded)."""
        leds = self.mouth
        if leds is None or not self.params.mouth or level == self._mouth_level:
            return
        try:
            if leds.is_open:
                leds.set_mouth(level)
            self._mouth_level = level
        except HalError as exc:
            if not self._mouth_failed:  # one fault per failure run, not 25 a second
                self._mouth_failed = True
                self._report_fault(DeviceOperationError(self.name, f"cannot move the mouth: {exc}"))
        else:
            self._mouth_failed = False

    def _on_worker_error(self, exc: BaseException) -> None:
        error = exc if isinstance(exc, HalError) else DeviceOperationError(self.name, f"speaker thread failed: {exc!r}")
        self._report_fault(error)

    def health(self) -> DeviceHealth:
        if not self.is_open:
            return DeviceHealth(False, "closed")
        worker = self._worker
        if worker is not None and worker.error is not None:
            return DeviceHealth(False, f"speaker thread failed: {worker.error}")
        return DeviceHealth(True)

    @property
    def player_command(self) -> list[str]:
        """The player command in use (``{file}`` not yet replaced)."""
        return list(self._player)
