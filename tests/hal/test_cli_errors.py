"""``mini``'s way out of every command: closed pipes, file system errors and non-finite numbers."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from mini_hw.cli import main
from mini_hw.cli.argtypes import finite_float, non_negative_float, probability

SPAM = """
import argparse, sys
import mini_hw.cli as cli

def build():
    parser = argparse.ArgumentParser(prog="mini")
    sub = parser.add_subparsers()
    spam = sub.add_parser("spam")
    spam.set_defaults(func=lambda args: [print("line", i) for i in range(200_000)] and 0)
    return parser

cli.build_parser = build
sys.exit(cli.main(["spam"]))
"""


def test_a_closed_pipe_ends_the_command_quietly() -> None:
    """``mini policy show | head``: the reader goes away; no BrokenPipeError traceback."""
    proc = subprocess.Popen([sys.executable, "-c", SPAM], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    assert proc.stdout.readline() == b"line 0\n"
    proc.stdout.close()  # what head does after its lines
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 1
    assert err == ""


def test_an_output_folder_under_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    afile = tmp_path / "results"
    afile.write_text("not a folder")
    assert main(["sim", "paper", "--out", str(afile / "run1"), "--quiet", "--no-plot"]) in (1, 2)
    err = capsys.readouterr().err.strip()
    assert err.startswith("mini: ") and "Not a directory" in err and "\n" not in err


def test_any_command_s_file_system_error_is_one_line_naming_the_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import mini_hw.cli as cli

    target = tmp_path / "file" / "out"

    def run(args: argparse.Namespace) -> int:
        target.mkdir(parents=True)
        return 0

    def build() -> argparse.ArgumentParser:
        parser = argparse.ArgumentParser(prog="mini")
        parser.add_subparsers().add_parser("write").set_defaults(func=run)
        return parser

    (tmp_path / "file").write_text("x")
    monkeypatch.setattr(cli, "build_parser", build)
    assert cli.main(["write"]) == 1
    assert capsys.readouterr().err == f"mini: {target}: Not a directory\n"


NON_FINITE = [
    ["tablet", "--duration", "nan"],
    ["dms", "run", "--duration", "inf"],
    ["dms", "run", "--save-every", "nan"],
    ["vad", "x.wav", "--threshold", "nan"],
]


@pytest.mark.parametrize("argv", NON_FINITE)
def test_non_finite_numbers_are_usage_errors(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "must be a finite number" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["nan", "NaN", "inf", "-inf", "1e999", "-1e999", "infinity"])
def test_finite_float_refuses_non_finite_values(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="finite"):
        finite_float(text)


def test_the_shared_types_accept_what_they_should() -> None:
    assert finite_float("-2.5") == -2.5 and non_negative_float("0") == 0.0 and probability("1") == 1.0
    for fn, text in ((non_negative_float, "-1"), (probability, "1.5"), (finite_float, "ten")):
        with pytest.raises(argparse.ArgumentTypeError):
            fn(text)
