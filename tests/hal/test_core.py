"""Clock, worker thread, event queue, typed params, servo planning, user-position tracking."""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dms.user_position import Detection, PositionTracker, UserPosition
from mini_hw import DeviceOperationError, EventQueue, SimulatedClock
from mini_hw.devices import DEFAULT_JOINTS, plan_move
from mini_hw.errors import JointLimitError
from mini_hw.params import ParamError, build_params
from mini_hw.worker import BackgroundWorker

ROOT = Path(__file__).resolve().parents[2]


def test_simulated_clock_sleep_advances_instantly() -> None:
    clock = SimulatedClock(5.0)
    clock.sleep(3600.0)
    assert clock.now() == 3605.0
    with pytest.raises(ValueError):
        clock.advance(-1)


def test_no_direct_wall_clock_calls_in_the_library() -> None:
    offenders = []
    for package in ("mini_hw", "dms", "hal_fakes"):
        for path in (ROOT / package).rglob("*.py"):
            if re.search(r"\btime\.(sleep|time)\(", path.read_text(encoding="utf-8")):
                offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []


def test_worker_exception_reaches_the_caller() -> None:
    done = threading.Event()

    def step() -> None:
        done.set()
        raise OSError("bus exploded")

    seen: list[BaseException] = []
    worker = BackgroundWorker("leds", step, on_error=seen.append)
    worker.start()
    done.wait(5)
    worker.stop()
    with pytest.raises(DeviceOperationError, match=r"leds: background thread failed: OSError\('bus exploded'\)"):
        worker.raise_if_failed()
    assert isinstance(seen[0], OSError)


def test_event_queue_is_bounded_and_counts_drops() -> None:
    queue: EventQueue[int] = EventQueue(maxlen=3)
    for i in range(5):
        queue.put(i)
    assert queue.drain() == [2, 3, 4]
    assert queue.dropped == 2 and len(queue) == 0


@dataclass(frozen=True)
class Inner:
    x: int
    y: float = 0.0


@dataclass(frozen=True)
class Outer:
    name: str = "a"
    mode: Literal["fast", "slow"] = "fast"
    inners: dict[str, Inner] = field(default_factory=dict)
    sizes: tuple[int, ...] = ()
    maybe: float | None = None


def test_params_nested_and_typed() -> None:
    built = build_params(Outer, {"mode": "slow", "inners": {"a": {"x": 1, "y": 2}}, "sizes": [1, 2], "maybe": 3})
    assert built == Outer("a", "slow", {"a": Inner(1, 2.0)}, (1, 2), 3.0)


@pytest.mark.parametrize(
    ("table", "key", "message"),
    [
        ({"mode": "warp"}, "mode", "must be one of"),
        ({"inners": {"a": {"x": 1.5}}}, "inners.a.x", "expected an integer"),
        ({"inners": {"a": {}}}, "inners.a.x", "required key is missing"),
        ({"sizes": [1, "2"]}, "sizes[1]", "expected an integer"),
        ({"name": True}, "name", "expected a string"),
        ({"extra": 1}, "extra", "unknown key"),
    ],
)
def test_params_errors_name_the_key(table: dict, key: str, message: str) -> None:
    with pytest.raises(ParamError) as info:
        build_params(Outer, table)
    assert info.value.key == key and message in info.value.message


@settings(max_examples=200, deadline=None)
@given(joint=st.sampled_from(list(DEFAULT_JOINTS)), target=st.floats(allow_nan=True, allow_infinity=True))
def test_plan_move_never_accepts_a_target_outside_the_limits(joint: str, target: float) -> None:
    cfg = DEFAULT_JOINTS[joint]
    try:
        plan = plan_move("servos", DEFAULT_JOINTS, {}, {joint: target})
    except JointLimitError as exc:
        assert exc.joint == joint
        assert not (cfg.min_deg <= target <= cfg.max_deg)
    else:
        assert cfg.min_deg <= plan[joint].target_deg <= cfg.max_deg
        assert 0 < plan[joint].speed_dps <= cfg.max_speed_dps


def test_tracker_paper_transitions() -> None:
    tracker = PositionTracker(confirm_s=10.0)
    assert tracker.update(Detection.FAR, 0.0) is UserPosition.FAR
    assert tracker.update(Detection.NEAR, 1.0) is UserPosition.SITTING
    assert tracker.update(Detection.NEAR, 10.9) is UserPosition.SITTING
    assert tracker.update(Detection.NEAR, 11.0) is UserPosition.NEAR
    assert tracker.update(Detection.FAR, 20.0) is UserPosition.STANDING_UP
    assert tracker.update(Detection.NEAR, 30.0) is UserPosition.NEAR, "stayed: the stand-up is undone"
    assert tracker.update(Detection.FAR, 31.0) is UserPosition.STANDING_UP
    assert tracker.update(Detection.FAR, 41.0) is UserPosition.FAR
    assert tracker.update(Detection.NONE, 42.0) is UserPosition.ABSENT


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(list(Detection)), st.floats(0.0, 30.0)), min_size=1, max_size=60))
def test_tracker_transitions_last_exactly_the_confirmation_time(steps: list[tuple[Detection, float]]) -> None:
    tracker = PositionTracker(confirm_s=10.0)
    now = 0.0
    previous = tracker.position
    entered = 0.0
    for detection, dt in steps:
        now += dt
        position = tracker.update(detection, now)
        transitional = (UserPosition.SITTING, UserPosition.STANDING_UP)
        if previous in transitional and position is previous:
            assert now - entered < 10.0
        if previous in transitional and position is not previous:
            assert now - entered >= 10.0
        if position in transitional and position is not previous:
            entered = now
        if position not in transitional:
            assert position.value == {"none": "absent"}.get(detection.value, detection.value)
        previous = position
