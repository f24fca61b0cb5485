"""``mini service install``: put the systemd unit and the udev rules of ``deploy/`` in place.

The unit's ``ExecStart`` is rewritten to the ``mini`` of the running Python environment (so a
virtualenv anywhere works), the rest is copied as it is. The files come from the source checkout
(``deploy/`` beside the packages), which is how docs/deploy.md installs the robot.
"""

from __future__ import annotations

import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

DEPLOY_DIR = Path(__file__).resolve().parents[2] / "deploy"
UNIT_NAME = "mini.service"
UDEV_NAME = "99-mini.rules"
DEFAULT_MINI = "/opt/mini/venv/bin/mini"


def mini_executable() -> str:
    """The ``mini`` script next to the running interpreter (a venv's bin/), else the unit's default."""
    candidate = Path(sys.executable).parent / "mini"
    return str(candidate) if candidate.exists() else DEFAULT_MINI


def unit_text(mini: str | None = None, deploy_dir: Path = DEPLOY_DIR) -> str:
    """The unit file with ``ExecStart`` pointing at ``mini``."""
    text = (deploy_dir / UNIT_NAME).read_text(encoding="utf-8")
    return text.replace(DEFAULT_MINI, mini or mini_executable())


def install(unit_dir: Path, udev_dir: Path, *, dry_run: bool = False, deploy_dir: Path = DEPLOY_DIR) -> Iterator[str]:
    """Write the unit and the rules; yields one line per file (what was, or would be, written)."""
    if not (deploy_dir / UNIT_NAME).is_file():
        raise OSError(f"{deploy_dir / UNIT_NAME} not found: install from a source checkout (docs/deploy.md)")
    unit = unit_text(deploy_dir=deploy_dir)
    if not dry_run:
        unit_dir.mkdir(parents=True, exist_ok=True)
        (unit_dir / UNIT_NAME).write_text(unit, encoding="utf-8")
    yield f"{'would write' if dry_run else 'wrote'} {unit_dir / UNIT_NAME}"
    if not dry_run:
        udev_dir.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(deploy_dir / UDEV_NAME, udev_dir / UDEV_NAME)
    yield f"{'would write' if dry_run else 'wrote'} {udev_dir / UDEV_NAME}"
    yield "next: systemctl daemon-reload && systemctl enable --now mini; udevadm control --reload && udevadm trigger"
