"""The real serial drivers pass the HAL contract suite, on the emulators over real ptys.

Driver and emulator share one :class:`SimulatedClock`, so ``advance`` moves the emulated servos
exactly as far as the contract expects while the bytes still travel through the pty.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from drivers.dynamixel.servos import DynamixelParams, DynamixelServos
from drivers.goldelox.eyes import GoldeloxEyes, GoldeloxParams
from hal_fakes.emulators.dynamixel import DynamixelEmulator
from hal_fakes.emulators.goldelox import GoldeloxEmulator
from mini_hw.clock import SimulatedClock
from mini_hw.device import Device
from mini_hw.testing.contract import EyesContract, ServosContract


class TestDynamixelServosOnEmulator(ServosContract):
    @pytest.fixture(autouse=True)
    def _bus(self, tmp_path: Path) -> Iterator[None]:
        self.clock = SimulatedClock()
        self.emulator = DynamixelEmulator([1, 2, 3, 4, 5], clock=self.clock, link=str(tmp_path / "servos"))
        with self.emulator:
            yield
        assert self.emulator.error is None

    def make_device(self) -> DynamixelServos:
        params = DynamixelParams(port=self.emulator.path, timeout_s=0.05)
        return DynamixelServos(params, clock=self.clock)

    def advance(self, device: Device, seconds: float) -> None:
        # Broadcasts get no reply: a round trip first makes sure the emulator has applied every
        # packet sent so far, so the time that passes now counts from after them.
        assert isinstance(device, DynamixelServos)
        device.bus.ping(1)
        self.clock.advance(seconds)

    def sent_count(self, device: Any) -> int | None:
        device.bus.ping(1)  # a round trip: every earlier broadcast has been processed
        return self.emulator.call(lambda: self.emulator.commands_received)


class TestGoldeloxEyesOnEmulators(EyesContract):
    @pytest.fixture(autouse=True)
    def _displays(self, tmp_path: Path) -> Iterator[None]:
        self.emulators = {side: GoldeloxEmulator(link=str(tmp_path / f"eye-{side}")) for side in ("left", "right")}
        with self.emulators["left"], self.emulators["right"]:
            yield
        assert all(e.error is None for e in self.emulators.values())

    def make_device(self) -> GoldeloxEyes:
        params = GoldeloxParams(
            left_port=self.emulators["left"].path, right_port=self.emulators["right"].path, timeout_s=0.2
        )
        return GoldeloxEyes(params, clock=SimulatedClock())
