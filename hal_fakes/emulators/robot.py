"""The whole robot on emulators: every emulator as its own process, and the config to reach them.

:class:`EmulatedRobot` starts the Dynamixel bus, both eyes, a socketcand CAN bus and the body
board, each a separate process (so a test or the soak can kill and restart any of them), with
every link under one directory the caller chooses, and writes ``DIR/mini-emulated.toml`` from
``configs/mini-emulated.toml`` with those paths and ports filled in. Run it as a process::

    python -m hal_fakes.emulators.robot --dir DIR    # prints DIR/mini-emulated.toml; Ctrl-C stops
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from types import FrameType, TracebackType

TEMPLATE = Path(__file__).resolve().parents[2] / "configs" / "mini-emulated.toml"
TEMPLATE_DIR, TEMPLATE_CAN_PORT, TEMPLATE_TABLET_PORT = "/tmp/mini-emulated", 29536, 28765
"""What the template says, and :meth:`EmulatedRobot.write_config` replaces."""
EMULATORS: tuple[str, ...] = ("can", "bodyboard", "servos", "eye-left", "eye-right")


def free_port() -> int:
    """A TCP port free on loopback now (the kernel's choice)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class EmulatedRobot:
    """The emulator processes of one robot, linked under ``directory``."""

    def __init__(self, directory: str | Path, *, can_port: int | None = None, tablet_port: int | None = None) -> None:
        self.dir = Path(directory).resolve()
        self.can_port = can_port if can_port is not None else free_port()
        self.tablet_port = tablet_port if tablet_port is not None else free_port()
        self.procs: dict[str, subprocess.Popen[str]] = {}
        self.config_path = self.dir / "mini-emulated.toml"

    def command(self, name: str, extra: Sequence[str] = ()) -> list[str]:
        return [*self._command(name), *extra]

    def _command(self, name: str) -> list[str]:
        py = [sys.executable, "-m"]
        if name == "can":
            return [*py, "hal_fakes.emulators.socketcand", "--port", str(self.can_port)]
        if name == "bodyboard":
            return [*py, "hal_fakes.emulators.bodyboard", "--port", str(self.can_port)]
        if name == "servos":
            return [*py, "hal_fakes.emulators.dynamixel", "--ids", "1,2,3,4,5", "--link", str(self.dir / "servos")]
        if name in ("eye-left", "eye-right"):
            return [*py, "hal_fakes.emulators.goldelox", "--link", str(self.dir / name)]
        raise KeyError(f"no emulator {name!r} (known: {', '.join(EMULATORS)})")

    def start(self, name: str | None = None, extra: Sequence[str] = ()) -> EmulatedRobot:
        """Start one emulator (with ``extra`` arguments, e.g. fault rates), or all in dependency
        order, and wait until each printed its address."""
        self.dir.mkdir(parents=True, exist_ok=True)
        for each in [name] if name is not None else list(EMULATORS):
            log = self.dir / f"{each}.log"  # a file, not a pipe nobody reads: it can never fill and block
            with log.open("a", encoding="utf-8") as err:
                proc = subprocess.Popen(self.command(each, extra), stdout=subprocess.PIPE, stderr=err, text=True)
            assert proc.stdout is not None
            line = proc.stdout.readline()  # each emulator prints its address once it serves
            if not line:
                proc.wait(10)
                _close_pipes(proc)
                tail = log.read_text(encoding="utf-8", errors="replace").strip().splitlines()[-1:]
                raise RuntimeError(f"emulator {each} did not start: {' '.join(tail)}")
            self.procs[each] = proc
        if name is None:
            self.write_config()
        return self

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """End one emulator abruptly (as a pulled cable or a board losing power)."""
        proc = self.procs.pop(name)
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(sig)
        proc.wait(10)
        _close_pipes(proc)
        if name in ("servos", "eye-left", "eye-right"):
            with contextlib.suppress(FileNotFoundError):
                (self.dir / name).unlink()  # SIGKILL leaves the emulator's link behind

    def write_config(self) -> Path:
        text = TEMPLATE.read_text(encoding="utf-8")
        text = text.replace(TEMPLATE_DIR, str(self.dir))
        text = text.replace(f"port = {TEMPLATE_CAN_PORT}\n", f"port = {self.can_port}\n")
        text = text.replace(f"port = {TEMPLATE_TABLET_PORT}\n", f"port = {self.tablet_port}\n")
        self.config_path.write_text(text, encoding="utf-8")
        return self.config_path

    def stop(self) -> None:
        for name in reversed(list(self.procs)):
            self.kill(name, signal.SIGTERM)

    def __enter__(self) -> EmulatedRobot:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()


def _close_pipes(proc: subprocess.Popen[str]) -> None:
    for pipe in (proc.stdout, proc.stderr):
        if pipe is not None:
            pipe.close()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hal_fakes.emulators.robot",
                                     description="Start every emulator of the robot; prints its config.")  # fmt: skip
    parser.add_argument("--dir", required=True, help="directory for the emulators' links and the config")
    args = parser.parse_args(argv)
    stopping = threading.Event()

    def stop(signum: int, frame: FrameType | None) -> None:
        stopping.set()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    robot = EmulatedRobot(args.dir)
    try:
        robot.start()
    except (RuntimeError, OSError) as exc:
        robot.stop()
        print(f"emulated robot: {exc}", file=sys.stderr)
        return 2
    print(robot.config_path, flush=True)
    try:
        while not stopping.wait(0.5):
            for name, proc in robot.procs.items():
                if proc.poll() is not None:
                    print(f"emulated robot: {name} exited ({proc.returncode})", file=sys.stderr)
                    return 1
    finally:
        robot.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
