"""The shipped Foxglove layout is current and names real channels; the ``--watch`` view draws the
drives, the action and the wellbeing, and explains the satiated start."""

from __future__ import annotations

import io
import json
from pathlib import Path

from rich.console import Console

from dms.params import DmsParams
from dms.simulation.sim import Simulation
from dms.telemetry.layout import build_layout
from dms.telemetry.watch import WatchView, bar, satiated_note, sparkline
from mini_hw import telemetry
from tests.telemetry.test_bus import FOXGLOVE_CHANNELS

LAYOUT = Path(__file__).resolve().parents[2] / "configs" / "foxglove" / "mini-layout.json"


def test_shipped_layout_is_the_generated_one() -> None:
    assert LAYOUT.read_text(encoding="utf-8") == build_layout()


def test_layout_refers_only_to_published_topics() -> None:
    text = LAYOUT.read_text(encoding="utf-8")
    json.loads(text)
    for used in ("/dms/state", "/dms/q_update", "/camera/color", "/perception/detections", "/perception/identity"):
        assert f'"{used}' in text and used in FOXGLOVE_CHANNELS


def test_bars_and_sparkline() -> None:
    assert bar(5.0, 10.0, 8.0, width=10) == "█████···|·"
    assert sparkline([0.0, 50.0, 100.0]) == "▁▅█"


def test_satiated_note_says_which_drive_activates_first() -> None:
    note = satiated_note(DmsParams(), {"interaction": 0.0, "rest": 0.0})
    assert "below its activation level" in note and "reaches its level within about" in note


def test_watch_view_follows_the_loop() -> None:
    out = io.StringIO()
    console = Console(file=out, width=140, force_terminal=False, color_system=None)
    simulation = Simulation(seed=2)
    view = WatchView(simulation.params, robot=simulation.robot, console=console)
    try:
        simulation.run(duration_s=5.0)
        early = _text(view)
        assert "satiated" in early and "interaction" in early and "wellbeing" in early
        assert "devices: camera ok" in early
        simulation.run(duration_s=600.0)
        later = _text(view)
        assert "t = 604 s" in later and "action:" in later
    finally:
        view.close()
        simulation.close()
    assert not telemetry.topic("/dms/state").subscribed


def _text(view: WatchView) -> str:
    buffer = io.StringIO()
    Console(file=buffer, width=140, color_system=None).print(view.render())
    return buffer.getvalue()
