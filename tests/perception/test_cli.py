"""``mini perception render`` / ``run`` and their scene syntax."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dms.simulation.perception_cli import Timeline, parse_scene
from hal_fakes.world.scene import SceneState
from mini_hw.cli import main


@settings(max_examples=50, deadline=None)
@given(kind=st.sampled_from(["far", "near"]), d=st.floats(0.05, 20.0), lat=st.floats(-10.0, 10.0))
def test_scene_specs_round_trip(kind: str, d: float, lat: float) -> None:
    state = parse_scene(f"{kind}:{d!r}:{lat!r}")
    assert state.present and state.distance_m == d and state.lateral_m == lat
    assert state.seated is (kind == "near")


def test_scene_defaults_and_away() -> None:
    assert parse_scene("absent") == SceneState.absent()
    assert parse_scene(" far ") == SceneState.far(3.0)
    assert parse_scene("near") == SceneState.near(0.5)
    away = parse_scene("away:2")
    assert away.present and not away.facing and away.distance_m == 2.0


@pytest.mark.parametrize(
    "spec", ["", "sitting", "far:", "far:abc", "far:1:2:3", "away:1:1", "near:0", "far:nan", "absent:3"]
)
def test_bad_scene_specs(spec: str) -> None:
    with pytest.raises(ValueError, match="scene"):
        parse_scene(spec)


def test_timeline() -> None:
    t = Timeline("0=absent, 10=far:3, 20=near")
    assert t.scene(0) == SceneState.absent() and t.scene(15) == SceneState.far(3.0) and t.scene(99).seated
    for bad in ["", "0=absent,0=far", "x=far", "absent", "-1=far"]:
        with pytest.raises(ValueError):
            Timeline(bad)


def test_render_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["perception", "render", "far:2.4", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "color.png").stat().st_size > 1000 and (tmp_path / "depth.png").is_file()
    assert "faces found: [(" in out


def test_run_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["perception", "run", "0=absent,3=near:0.5", "--seconds", "16", "--fps", "5"]) == 0
    out = capsys.readouterr().out
    assert "position sitting" in out and "position near" in out and " 0 timeouts" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["perception", "render", "nowhere"],
        ["perception", "run", "1=far,0=near"],
        ["perception", "run", "0=far", "--fps", "0"],
        ["perception", "run", "0=far", "--seconds", "-1"],
    ],
)
def test_bad_input_is_a_one_line_error_and_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mini perception:") and "\n" not in err
