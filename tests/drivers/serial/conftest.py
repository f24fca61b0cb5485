"""Fixtures: emulators served on real ptys in this process, and drivers opened on them."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import TypeVar

import pytest

from drivers.dynamixel.servos import DynamixelParams, DynamixelServos
from drivers.goldelox.eyes import GoldeloxEyes, GoldeloxParams
from hal_fakes.emulators.dynamixel import DynamixelEmulator
from hal_fakes.emulators.goldelox import GoldeloxEmulator
from hal_fakes.emulators.pty import PtyEmulator
from mini_hw.clock import SimulatedClock

E = TypeVar("E", bound=PtyEmulator)


@pytest.fixture
def emu_clock() -> SimulatedClock:
    """The emulated servos' clock: motion happens only when a test advances it."""
    return SimulatedClock()


@contextlib.contextmanager
def serving(emulator: E) -> Iterator[E]:
    """Run ``emulator`` for the block; its thread must not have failed when it stops."""
    emulator.start()
    try:
        yield emulator
    finally:
        emulator.stop()
        assert emulator.error is None, f"emulator thread failed: {emulator.error!r}"


@pytest.fixture
def dxl_emulator(tmp_path: Path, emu_clock: SimulatedClock) -> Iterator[DynamixelEmulator]:
    with serving(DynamixelEmulator([1, 2, 3, 4, 5], clock=emu_clock, link=str(tmp_path / "servos"))) as emulator:
        yield emulator


def dxl_params(path: str, **overrides: object) -> DynamixelParams:
    values: dict[str, object] = {"port": path, "timeout_s": 0.05, "retries": 2, "reconnect_interval_s": 0.0}
    values.update(overrides)
    return DynamixelParams(**values)  # type: ignore[arg-type]


@pytest.fixture
def servos(dxl_emulator: DynamixelEmulator) -> Iterator[DynamixelServos]:
    device = DynamixelServos(dxl_params(dxl_emulator.path), clock=SimulatedClock())
    device.open()
    try:
        yield device
    finally:
        device.close()


@pytest.fixture
def eye_emulators(tmp_path: Path) -> Iterator[dict[str, GoldeloxEmulator]]:
    """Two emulated displays (left, right) on their own ptys, at stable link paths."""
    emulators = {side: GoldeloxEmulator(link=str(tmp_path / f"eye-{side}")) for side in ("left", "right")}
    for emulator in emulators.values():
        emulator.start()
    try:
        yield emulators
    finally:
        for emulator in emulators.values():
            emulator.stop()
            assert emulator.error is None, f"emulator thread failed: {emulator.error!r}"


def eye_params(emulators: dict[str, GoldeloxEmulator], **overrides: object) -> GoldeloxParams:
    values: dict[str, object] = {
        "left_port": emulators["left"].path,
        "right_port": emulators["right"].path,
        "timeout_s": 0.2,
        "reconnect_interval_s": 0.0,
    }
    values.update(overrides)
    return GoldeloxParams(**values)  # type: ignore[arg-type]


@pytest.fixture
def eyes(eye_emulators: dict[str, GoldeloxEmulator]) -> Iterator[GoldeloxEyes]:
    device = GoldeloxEyes(eye_params(eye_emulators), clock=SimulatedClock())
    device.open()
    try:
        yield device
    finally:
        device.close()
