"""Property tests of the telemetry's parsers and invariants: no input crashes a parser, replay
tapes hand out each event once, in order, never early."""

from __future__ import annotations

import contextlib
import ipaddress
import tempfile
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from dms.telemetry.foxglove_sink import parse_endpoint
from drivers.replay.events import EventTape
from mini_hw.cli.device_commands import parse_color
from mini_hw.devices import RGB
from mini_hw.recording import RecordingError, read_json_topics, read_metadata


@given(st.text(max_size=40))
def test_parse_endpoint_gives_a_loopback_endpoint_or_one_error(text: str) -> None:
    try:
        host, port = parse_endpoint(text)
    except ValueError as exc:
        assert str(exc).startswith("--live")
        return
    assert 0 <= port <= 65535
    assert host == "localhost" or ipaddress.ip_address(host).is_loopback


@given(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
def test_parse_color_reads_back_what_it_is_given(r: int, g: int, b: int) -> None:
    assert parse_color(f"{r},{g},{b}") == RGB(r, g, b)
    assert parse_color(f"#{r:02x}{g:02x}{b:02x}") == RGB(r, g, b)


@given(st.text(max_size=30))
def test_parse_color_never_crashes(text: str) -> None:
    with contextlib.suppress(ValueError):  # an RGB, or ValueError: nothing else
        parse_color(text)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=300))
def test_any_bytes_are_a_recording_or_one_error(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "x.mcap"
        path.write_bytes(b"\x89MCAP0\r\n" + data if data[:1] == b"\x00" else data)
        for read in (lambda: read_json_topics(path, ["/dms/state"]), lambda: read_metadata(path, "mini")):
            try:
                read()
            except RecordingError as exc:
                assert str(exc).startswith(str(path)) and "\n" not in str(exc)


@given(st.lists(st.floats(0, 100, allow_nan=False), max_size=30), st.lists(st.floats(0, 120, allow_nan=False),
                                                                            max_size=30))  # fmt: skip
def test_event_tape_hands_out_each_event_once_in_order_never_early(times: list[float], polls: list[float]) -> None:
    items = [(t, i) for i, t in enumerate(sorted(times))]
    tape = EventTape(items)
    got: list[int] = []
    for now in [*sorted(polls), 1000.0]:
        due = tape.due(now)
        assert all(items[i][0] <= now + 1e-9 for i in due)
        got.extend(due)
    assert got == list(range(len(items))) and tape.remaining == 0
