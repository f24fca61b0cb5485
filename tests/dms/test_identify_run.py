"""Identification on the robot's path (``mini sim-run --identify``: ``mini run``'s service with a
simulated user wearing a face in front of the fake camera), on a simulated clock: an unknown face
that stays becomes guest-1, the loop decides with guest-1's Q-table from the next decision
boundary on (never mid-behaviour), ``/perception/identity`` is recorded, and ``mini replay`` of
the recording gives the same decisions. Without the [identify] extra, ``--identify`` says so in
one line and the loop runs as before."""

from __future__ import annotations

import importlib.util
import json
import sqlite3
from pathlib import Path

import pytest
from mcap.reader import make_reader

from mini_hw.cli import main
from tests.dms.simclock import simulate_the_clock
from tests.service.procs import FAST_DMS

HAS_IDENTIFY = importlib.util.find_spec("dlib") is not None and importlib.util.find_spec("face_recognition_models")
needs_identify = pytest.mark.skipif(not HAS_IDENTIFY, reason='needs the [identify] extra: pip install -e ".[identify]"')

STANDING_USER = """
[sim]
profile = "stander"

[sim.profiles.stander]
start = "room"
answer_call_p = 0.0
wander_mean_s = 0.0
sleep_move_mean_s = 0.0
"""
"""A user who stands in the room, face to the camera, and never comes closer."""


def _robot_file(tmp_path: Path, extra: str = "") -> Path:
    """The fast DMS config with the camera detector at 10 fps, a user standing in view, ``extra``."""
    config = tmp_path / "mini.toml"
    config.write_text(FAST_DMS.read_text().replace("[perception]\n", "[perception]\nframe_rate_hz = 10.0\n")
                      + STANDING_USER + extra)  # fmt: skip
    return config


def _topic(path: Path, topic: str) -> list[dict]:  # type: ignore[type-arg]
    with path.open("rb") as f:
        return [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=[topic])]


@pytest.mark.slow  # many seconds of wall time: `-m slow`, run by .ci/run
@needs_identify
def test_an_unknown_face_becomes_guest_1_and_the_run_replays_exactly(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    simulate_the_clock(monkeypatch)
    config = _robot_file(tmp_path)
    db, recording = tmp_path / "learning.sqlite", tmp_path / "run.mcap"
    code = main(["sim-run", "--config", str(config), "--db", str(db), "--identify", "--face", "grace_hopper",
                 "--seed", "3", "--duration", "14", "--log-level", "warning", "--record", str(recording)])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert captured.out.startswith("user guest-1:"), captured.out
    identity = _topic(recording, "/perception/identity")
    states = _topic(recording, "/dms/state")
    assert len(identity) == len(states) > 100
    assert identity[0]["state"] in ("nobody", "identifying") and identity[0]["user"] is None
    made = next(i for i, m in enumerate(identity) if m["user"] == "guest-1")
    assert identity[made]["source"] == "guest" and identity[made - 1]["state"] == "unknown"
    assert identity[made]["t_s"] - identity[0]["t_s"] >= 10.0  # the unknown face stayed guest_after_s
    # The loop switched at a decision boundary: the tick it did, no action was running before it.
    switched = next(i for i, m in enumerate(identity) if m["loop_user"] == "guest-1")
    assert switched >= made and states[switched - 1]["action"] in (None, states[switched]["action"])
    assert all(s["user_id"] == ("default" if i < switched else "guest-1") for i, s in enumerate(states))
    with sqlite3.connect(db) as raw:
        users = {u for (u,) in raw.execute("SELECT DISTINCT user_id FROM q_values")}
    assert "guest-1" in users
    assert main(["replay", str(recording), "--out", str(tmp_path / "R"), "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "decisions identical to the recording" in out, out


def test_without_the_extra_identify_says_so_and_runs_as_before(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    caplog: pytest.LogCaptureFixture,
) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "dlib", None)  # as on a machine without the extra: import dlib fails
    monkeypatch.delitem(sys.modules, "dms.perception.identity_dlib", raising=False)
    simulate_the_clock(monkeypatch)
    config = tmp_path / "mini.toml"
    config.write_text(FAST_DMS.read_text())
    caplog.set_level("WARNING")
    code = main(["run", "--config", str(config), "--db", str(tmp_path / "l.sqlite"), "--identify", "--duration", "2"])
    assert code == 0
    assert capsys.readouterr().out.startswith("user default:")
    lines = [r.getMessage() for r in caplog.records if "identification unavailable" in r.getMessage()]
    assert len(lines) == 1 and 'pip install -e ".[identify]"' in lines[0], caplog.text


@needs_identify
def test_an_enrolled_face_picks_that_user_and_user_pins(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from hal_fakes.world.faces import face_photo

    simulate_the_clock(monkeypatch)
    # The CPU budget lifted (a whole core): the looks come at the vote's own 0.3 s, whatever this
    # machine's speed (the budget's spacing is tests/perception/test_vote_budget.py's).
    config = _robot_file(tmp_path, "\n[perception.identity.vote]\ncpu_budget = 1.0\n")
    db = tmp_path / "learning.sqlite"
    assert main(["users", "enroll", "Grace", str(face_photo("grace_hopper").path), "--db", str(db)]) == 0
    capsys.readouterr()
    run = ["sim-run", "--config", str(config), "--db", str(db), "--identify", "--face", "grace_hopper", "--seed", "3",
           "--duration", "4", "--log-level", "warning"]  # fmt: skip
    assert main([*run, "--record", str(tmp_path / "a.mcap")]) == 0
    assert capsys.readouterr().out.startswith("user Grace:")
    identity = _topic(tmp_path / "a.mcap", "/perception/identity")
    first = next(m for m in identity if m["user"] is not None)
    assert (first["user"], first["source"], first["votes"]) == ("Grace", "camera", 3)
    assert first["t_s"] - identity[0]["t_s"] < 2.0  # three looks at the identifier's rate
    assert main([*run, "--user", "pinned", "--record", str(tmp_path / "b.mcap")]) == 0
    assert capsys.readouterr().out.startswith("user pinned:")
    identity = _topic(tmp_path / "b.mcap", "/perception/identity")
    assert identity[-1]["user"] == "Grace" and {m["loop_user"] for m in identity} == {"pinned"}
    assert all(m["pinned"] for m in identity)
