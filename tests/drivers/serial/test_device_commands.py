"""``mini servo move|read`` and ``mini eyes show`` on the emulated Dynamixel bus and Goldelox
displays, through the real drivers from a config."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from hal_fakes.emulators.dynamixel import DynamixelEmulator
from hal_fakes.emulators.goldelox import GoldeloxEmulator
from mini_hw.cli import main


@pytest.fixture
def live_servos(tmp_path: Path) -> Iterator[DynamixelEmulator]:
    """Servos that move on the wall clock (the command waits for them on the wall clock)."""
    emulator = DynamixelEmulator([1, 2, 3, 4, 5], link=str(tmp_path / "servos"))
    emulator.start()
    try:
        yield emulator
    finally:
        emulator.stop()
        assert emulator.error is None


def _servo_config(tmp_path: Path, emulator: DynamixelEmulator) -> str:
    cfg = tmp_path / "servos.toml"
    cfg.write_text(f'[servos]\ndriver = "dynamixel"\nport = "{emulator.path}"\ntimeout_s = 0.05\n'
                   "reconnect_interval_s = 0.0\n")  # fmt: skip
    return str(cfg)


def test_servo_move_and_read_on_the_emulated_bus(
    tmp_path: Path, live_servos: DynamixelEmulator, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = _servo_config(tmp_path, live_servos)
    assert main(["servo", "move", "head_pan", "4", "--speed", "90", "--config", cfg]) == 0
    out = capsys.readouterr().out
    assert out.startswith("head_pan ") and abs(float(out.split()[1]) - 4.0) < 0.5
    assert not any(servo.torque for servo in live_servos.servos.values())  # nothing left holding
    assert main(["servo", "read", "--config", cfg]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == ["base", "left_arm", "right_arm", "head_pan", "head_tilt"]
    assert abs(float(lines[3].split()[1]) - 4.0) < 0.5


def test_servo_move_outside_the_limits_sends_nothing(
    tmp_path: Path, live_servos: DynamixelEmulator, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["servo", "move", "head_tilt", "80", "--config", _servo_config(tmp_path, live_servos)]) == 2
    assert "outside the limits" in capsys.readouterr().err


def test_eyes_show_on_the_emulated_displays(
    tmp_path: Path, eye_emulators: dict[str, GoldeloxEmulator], capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "eyes.toml"
    cfg.write_text(f'[eyes]\ndriver = "goldelox"\nleft_port = "{eye_emulators["left"].path}"\n'
                   f'right_port = "{eye_emulators["right"].path}"\ntimeout_s = 0.5\n')  # fmt: skip
    assert main(["eyes", "show", "happy", "--config", str(cfg)]) == 0
    assert capsys.readouterr().out.strip() == "both eyes: happy"
    assert all(e.framebuffer.any() for e in eye_emulators.values())  # something was drawn on both
