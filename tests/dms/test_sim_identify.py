"""``mini sim users --identify``: the simulated users visit one robot in turns, each with their own
photographed face on the fake camera; the identifier, the vote and the loop's switch pick each
one's Q-table; the visitor nobody enrolled becomes guest-1. Through ``mini_hw.cli.main``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mini_hw.cli import main
from tests.dms.test_identify_run import needs_identify


@pytest.mark.slow  # a minute of CPU (the rendered frames and the face model): `-m slow`, run by .ci/run
@needs_identify
def test_visits_in_turns_decide_under_each_user_s_own_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "users"
    code = main(["sim", "users", "--identify", "--minutes", "24", "--turn-min", "6", "--out", str(out), "--quiet"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    summary = json.loads((out / "summary.json").read_text())
    users = summary["users"]
    assert list(users) == ["student", "never_plays", "visitor-1"]
    assert users["visitor-1"]["loop_user_id"] == "guest-1" and users["visitor-1"]["guest"]
    for name, u in users.items():
        assert u["visits"] >= 1 and u["decisions"] > 0, (name, u)
        assert u["share_right"] >= 0.9, (name, u)  # without identification it would be about 1/3
    assert set(summary["decisions_by_loop_user"]) <= {"default", "student", "never_plays", "guest-1"}
    assert summary["user_switches"] >= 3 and summary["faces_identified"] > 0
    assert "policies differ between users" in printed.out and "guest-1" in printed.out
    assert (out / "report.md").read_text().startswith("# Several users")


def test_identify_refuses_an_unknown_guest_profile(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sim", "users", "--identify", "--guests", "nobody", "--out", str(tmp_path / "u"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "--guests: unknown profile(s) nobody" in err and len(err.strip().splitlines()) == 1, err


class _SlowEmbedder:
    """The shipped embedder on a slower machine: each embedding burns ``extra_s`` more CPU."""

    def __init__(self, inner: object, extra_s: float) -> None:
        self.inner, self.extra_s = inner, extra_s

    def __getattr__(self, name: str) -> object:
        return getattr(self.inner, name)

    def embed(self, *args: object, **kwargs: object) -> object:
        import time

        end = time.thread_time() + self.extra_s
        while time.thread_time() < end:
            pass
        return self.inner.embed(*args, **kwargs)  # type: ignore[attr-defined]


@pytest.mark.slow  # two runs of a few simulated minutes: `-m slow`, run by .ci/run
@needs_identify
def test_a_seed_gives_the_same_run_on_a_slower_machine(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """The vote spaces its looks by their CPU cost; in a simulation that cost is modelled, not
    measured, so a machine twice as slow at identifying makes the same decisions."""
    import dms.simulation.identify as identify

    args = ["sim", "users", "--identify", "--minutes", "4", "--turn-min", "2", "--seed", "3", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "fast")]) == 0
    load = identify.load_embedder
    monkeypatch.setattr(identify, "load_embedder", lambda *a, **k: _SlowEmbedder(load(*a, **k), 0.15))
    assert main([*args, "--out", str(tmp_path / "slow")]) == 0
    capsys.readouterr()
    fast = json.loads((tmp_path / "fast" / "summary.json").read_text())
    slow = json.loads((tmp_path / "slow" / "summary.json").read_text())
    for run in (fast, slow):  # what this machine measured, not what the simulation decided
        for measured in ("wall_s", "cpu_s", "identification_cpu_s"):
            run.pop(measured, None)
    assert fast["faces_identified"] > 0
    assert slow == fast

