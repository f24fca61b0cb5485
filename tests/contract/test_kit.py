"""The contract suite itself: an implementation that lets a non-HAL exception escape, accepts a
bad input, raises another HAL error than the interface's, or crashes on an edge input fails it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

BROKEN_LEDS = """
from mini_hw.clock import SimulatedClock
from mini_hw.errors import InvalidCommandError
from mini_hw.testing.contract import LedsContract
from hal_fakes import FakeLeds


class CarelessLeds(FakeLeds):
    def set_heart(self, color, bpm=None):  # skips the interface's checks, as a careless driver might
        self._set_heart(color, 0.0 if bpm is None else bpm)
        color.r  # AttributeError for "red", as the CAN driver crashed before the checks moved

    def set_brightness(self, brightness):
        if not isinstance(brightness, float):
            raise InvalidCommandError(self.name, "brightness must be a float")  # the wrong HAL error
        super().set_brightness(brightness)

    def _set_mouth(self, level, color):
        if level == 8:
            raise KeyError(level)  # a hook bug only an edge input finds
        super()._set_mouth(level, color)


class TestCarelessLeds(LedsContract):
    def make_device(self):
        return CarelessLeds(clock=SimulatedClock())
"""


def test_a_driver_that_breaks_the_contract_fails_it(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_careless=BROKEN_LEDS)
    result = pytester.runpytest("-p", "no:cacheprovider", "-k", "bad_inputs or edge_inputs")
    result.assert_outcomes(failed=2)
    out = result.stdout.str()
    assert "- set_heart('red'): AttributeError escaped" in out
    assert "every error must be a HalError" in out
    assert "- set_heart(bpm=-5): accepted; the contract wants InvalidCommandError" in out
    assert "- set_brightness(True): raised InvalidCommandError" in out
    assert "the contract wants InvalidArgumentTypeError" in out
    assert "- set_mouth(np.int64(8)): KeyError" in out


def test_the_fakes_pass_the_same_contract(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_fine=BROKEN_LEDS.replace("return CarelessLeds(", "return FakeLeds("))
    result = pytester.runpytest("-p", "no:cacheprovider", "-k", "bad_inputs or edge_inputs")
    result.assert_outcomes(passed=2)


def test_the_kit_is_installed_and_needs_no_upper_layer(tmp_path: Path) -> None:
    """Driver authors import it from the installed package, outside this repository; it loads
    no driver, fake or DMS module."""
    code = (
        "import sys, mini_hw.testing.contract as c; "
        "print(c.LedsContract.__module__); "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'drivers', 'hal_fakes', 'dms', 'tests'}))"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split("\n")[:2] == ["mini_hw.testing.actuator_contracts", "[]"]
