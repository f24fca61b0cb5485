"""The ``mini`` command.

Each subcommand lives in its own module with a ``register(subparsers)`` function that adds its
parser and sets ``func`` (a callable taking the parsed arguments and returning an exit status).
argparse needs every parser up front, so registration imports the small CLI modules; those import
drivers, OpenCV or matplotlib only inside their commands, so ``mini --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from mini_hw.errors import ConfigError, HalError

COMMAND_MODULES: list[str] = [
    "mini_hw.cli.devices",
    "mini_hw.cli.vad",
    "dms.cli",
    "dms.perception.cli",
    "drivers.tablet.cli",
]
"""Modules that contribute subcommands; later layers append theirs."""

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mini", description="Run and inspect Mini, the social robot.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or EXIT_OK)
    except ConfigError as exc:
        print(f"mini: config error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except HalError as exc:
        print(f"mini: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("mini: interrupted", file=sys.stderr)
        return 130
