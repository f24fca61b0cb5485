"""Debouncing and board-clock mapping: pure logic, property-tested."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.bodyboard.debounce import PadDebouncer
from drivers.bodyboard.link import BoardClockMapper

PADS = ("head", "belly", "left_arm", "right_arm")


def test_a_held_touch_gives_one_event_stamped_when_it_began() -> None:
    d = PadDebouncer(PADS, 0.03)
    assert d.update(0b0001, 1.00) == []
    assert d.update(0b0001, 1.02) == []
    events = d.update(0b0001, 1.03)
    assert [(e.pad, e.touched, e.timestamp) for e in events] == [("head", True, 1.00)]
    assert d.stable["head"] is True


def test_a_glitch_shorter_than_the_debounce_gives_nothing() -> None:
    d = PadDebouncer(PADS, 0.03)
    assert d.update(0b0010, 1.00) == []
    assert d.update(0b0000, 1.01) == []
    assert d.tick(5.0) == []
    assert not any(d.stable.values())


def test_tick_confirms_without_a_new_frame() -> None:
    d = PadDebouncer(PADS, 0.03)
    d.update(0b1000, 2.0)
    assert d.tick(2.029) == []
    assert [(e.pad, e.touched) for e in d.tick(2.031)] == [("right_arm", True)]


def test_stale_samples_are_ignored() -> None:
    d = PadDebouncer(PADS, 0.0)
    assert len(d.update(0b1, 2.0)) == 1
    assert d.update(0b0, 1.0) == []
    assert d.stable["head"] is True


samples = st.lists(st.tuples(st.integers(0, 15), st.floats(0.0, 0.2)), min_size=1, max_size=40)


@settings(max_examples=150)
@given(samples, st.floats(0.0, 0.1))
def test_events_alternate_per_pad_and_are_in_time_order(seq: list[tuple[int, float]], debounce: float) -> None:
    d = PadDebouncer(PADS, debounce)
    t = 0.0
    events = []
    for mask, dt in seq:
        t += dt
        events += d.update(mask, t)
    events += d.tick(t + 10.0)
    last: dict[str, bool] = {p: False for p in PADS}
    for e in events:
        assert e.touched != last[e.pad], "two events in a row with the same state"
        last[e.pad] = e.touched
    # After a long quiet time the stable state is the last raw sample.
    final_mask = seq[-1][0]
    assert d.stable == {p: bool(final_mask >> i & 1) for i, p in enumerate(PADS)}
    assert last == d.stable


@settings(max_examples=150)
@given(st.lists(st.tuples(st.integers(0, 15), st.floats(0.001, 0.2)), min_size=1, max_size=40), st.floats(0.001, 0.1))
def test_every_confirmed_state_held_for_the_debounce_time(seq: list[tuple[int, float]], debounce: float) -> None:
    d = PadDebouncer(PADS, debounce)
    t = 0.0
    raw: list[tuple[float, int]] = []
    for mask, dt in seq:
        t += dt
        raw.append((t, mask))
        for e in d.update(mask, t):
            i = PADS.index(e.pad)
            held = [m for (ts, m) in raw if e.timestamp <= ts <= t]
            assert all(bool(m >> i & 1) == e.touched for m in held)
            assert t - e.timestamp >= debounce


def test_clock_mapper_takes_the_fastest_frame_as_the_offset() -> None:
    m = BoardClockMapper()
    # Latency varies; one frame (k = 3) travelled with no delay: from then on times are exact.
    delays = [0.004, 0.009, 0.002, 0.0, 0.006, 0.003]
    mapped = [m.to_host(1000 * k, 100.0 + k + d) for k, d in enumerate(delays)]
    assert mapped[3:] == [100.0 + k for k in range(3, 6)]
    assert all(t <= 100.0 + k + d for k, (t, d) in enumerate(zip(mapped, delays, strict=True)))


def test_clock_mapper_forgets_history_when_the_board_reboots() -> None:
    m = BoardClockMapper()
    m.to_host(500_000, 10.0)
    assert m.to_host(100, 20.0) == 20.0
    m.to_host(3_000, 22.9)
    assert m.to_host(50, 23.0) == 23.0, "a reboot seconds after the last one is a reboot too"
    assert m.to_host(40, 23.01) == pytest.approx(22.99), "a few ms out of order is not"


@settings(max_examples=60)
@given(st.lists(st.floats(0.0, 0.02), min_size=1, max_size=30), st.integers(0, 2**32 - 1))
def test_mapped_times_never_exceed_reception_and_survive_the_wrap(delays: list[float], start_ms: int) -> None:
    m = BoardClockMapper()
    host0 = 50.0
    mapped = []
    for k, delay in enumerate(delays):
        board_ms = (start_ms + 100 * k) % 2**32
        rx = host0 + 0.1 * k + delay
        t = m.to_host(board_ms, rx)
        assert t <= rx
        mapped.append(t)
    assert all(b - a > 0.05 for a, b in zip(mapped, mapped[1:], strict=False))
