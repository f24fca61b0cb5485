"""The ``mini`` command: device listing, and one-line config errors with exit status 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mini_hw.cli import main


def test_devices_lists_every_device_as_ok(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    for kind in ("camera", "touch", "voice", "leds", "eyes", "servos", "tablet", "speaker"):
        assert any(line.startswith(kind) and line.endswith("ok") for line in out.splitlines()), out


def test_device_that_fails_is_reported_with_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "r.toml"
    path.write_text('[camera]\nfault = "disconnect"\n')
    assert main(["devices", "--config", str(path)]) == 1
    assert "camera   fake" in capsys.readouterr().out


def test_bad_config_is_one_line_and_exit_2(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('[servos]\ndriver = "dynamixle"\n')
    proc = subprocess.run(
        [sys.executable, "-m", "mini_hw.cli", "devices", "--config", str(path)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "bad.toml [servos] key 'driver': unknown driver 'dynamixle'" in lines[0]


def test_no_command_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "usage: mini" in capsys.readouterr().out
