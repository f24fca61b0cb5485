"""The rules every device follows, and the machinery of the bad-input and edge-input tables."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import pytest

from mini_hw.device import Device
from mini_hw.errors import DeviceClosedError, HalError


@dataclass(frozen=True)
class BadInput:
    """A call every implementation must refuse with exactly ``error``, before anything is sent."""

    name: str
    call: Callable[[Any], object]
    error: type[HalError]


@dataclass(frozen=True)
class EdgeInput:
    """A call at the edge of what the interface accepts (bounds, numpy scalars...): every
    implementation must carry it out without raising."""

    name: str
    call: Callable[[Any], object]


class DeviceContract:
    """Lifecycle rules shared by every device, and the table-driven input checks.

    Subclasses set ``bad_inputs`` / ``edge_inputs`` (the interface's tables, the same for every
    implementation) and may override :meth:`snapshot` (what a refused call must leave unchanged)
    and :meth:`sent_count` (how many commands reached the hardware).
    """

    interface: type[Device] = Device
    bad_inputs: Sequence[BadInput] = ()
    edge_inputs: Sequence[EdgeInput] = ()

    def make_device(self) -> Device:
        """Return a new, unopened device of the implementation under test."""
        raise NotImplementedError

    def advance(self, device: Device, seconds: float) -> None:
        """Let ``seconds`` of device time pass (simulated clocks jump, real ones wait)."""
        device.clock.sleep(seconds)

    def sent_count(self, device: Any) -> int | None:
        """How many commands reached the hardware so far, if the implementation can tell."""
        return None

    def snapshot(self, device: Any) -> object:
        """What a refused call must not change (the interface's observable state)."""
        return None

    @pytest.fixture
    def device(self) -> Iterator[Any]:
        dev = self.make_device()
        dev.open()
        try:
            yield dev
        finally:
            dev.close()

    def test_implements_interface(self) -> None:
        assert isinstance(self.make_device(), self.interface)

    def test_open_and_close_are_idempotent(self) -> None:
        dev = self.make_device()
        assert not dev.is_open
        dev.open()
        dev.open()
        assert dev.is_open
        dev.close()
        dev.close()
        assert not dev.is_open

    def test_healthy_when_open_and_not_when_closed(self) -> None:
        dev = self.make_device()
        with dev:
            assert dev.health().ok, dev.health().detail
        assert not dev.health().ok

    def test_context_manager_closes(self) -> None:
        dev = self.make_device()
        with dev as opened:
            assert opened is dev and dev.is_open
        assert not dev.is_open

    def test_reopen_after_close(self) -> None:
        dev = self.make_device()
        dev.open()
        dev.close()
        dev.open()
        assert dev.is_open and dev.health().ok
        dev.close()

    def test_errors_name_the_device(self) -> None:
        dev = self.make_device()
        with pytest.raises(HalError) as info:
            self.any_operation(dev)
        assert dev.name in str(info.value)

    def any_operation(self, device: Any) -> None:
        """One operation of the interface; called on a closed device it must raise."""
        raise NotImplementedError

    def test_operation_on_closed_device_raises(self) -> None:
        with pytest.raises(DeviceClosedError):
            self.any_operation(self.make_device())

    # -- the input tables --------------------------------------------------------------------
    def test_bad_inputs_are_refused_with_the_hal_error(self, device: Any) -> None:
        """Every bad input of the interface's table raises exactly its HAL error, naming the
        device, and changes nothing; any other exception (AttributeError, KeyError, a bare
        TypeError...) escaping from the implementation fails the contract."""
        problems = [p for bad in self.bad_inputs if (p := self._refusal_problem(device, bad))]
        assert not problems, f"{len(problems)} of {len(self.bad_inputs)} bad inputs:\n" + "\n".join(problems)
        assert device.health().ok, "the device is unhealthy after refusing bad inputs"

    def _refusal_problem(self, device: Any, bad: BadInput) -> str:
        before, sent = self.snapshot(device), self.sent_count(device)
        try:
            bad.call(device)
        except HalError as exc:
            if type(exc) is not bad.error:
                return f"- {bad.name}: raised {type(exc).__name__} ({exc}), the contract wants {bad.error.__name__}"
            if device.name not in str(exc):
                return f"- {bad.name}: the error does not name the device {device.name!r}: {exc}"
        except Exception as exc:  # noqa: BLE001 - reporting any non-HAL exception is the point
            return f"- {bad.name}: {type(exc).__name__} escaped ({exc!r}); every error must be a HalError"
        else:
            return f"- {bad.name}: accepted; the contract wants {bad.error.__name__}"
        if self.snapshot(device) != before:
            return f"- {bad.name}: refused, but the device's state changed"
        if sent is not None and self.sent_count(device) != sent:
            return f"- {bad.name}: refused, but a command reached the hardware"
        return ""

    def test_edge_inputs_are_accepted(self, device: Any) -> None:
        """Every edge input (bounds, numpy scalars...) is carried out without raising."""
        problems = []
        for edge in self.edge_inputs:
            try:
                edge.call(device)
            except Exception as exc:  # noqa: BLE001 - every exception is a contract violation here
                problems.append(f"- {edge.name}: {type(exc).__name__}: {exc}")
        assert not problems, f"{len(problems)} of {len(self.edge_inputs)} edge inputs failed:\n" + "\n".join(problems)
