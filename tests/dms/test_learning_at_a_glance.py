"""A state never tried reads "not learned" (policy show, mini sim, report.md), and the report
draws the policy beside Figure 8 and the actions under the wellbeing plot."""

from __future__ import annotations

from pathlib import Path

import pytest

from dms.learning import NOT_LEARNED, QTable, policy_table_text
from dms.params import DmsParams
from mini_hw.cli import main

SHORT = "[[dms.phases]]\nname = 'exploration_1'\nduration_min = 3\nalpha = 0.8\ntemperature = 100\n"


def test_untried_states_are_not_learned_and_tried_ones_show_their_action() -> None:
    params = DmsParams()
    table = QTable(params.motivations, params.learning)
    assert all(a == NOT_LEARNED for row in table.learned_policy().values() for a in row.values())
    table.update(("social", "near"), "play_game", 5.0, ("social", "near"), 0.5)
    policy = table.learned_policy()
    assert policy["social"]["near"] == "play_game" and policy["social"]["far"] == NOT_LEARNED
    assert table.policy()["social"]["far"] != NOT_LEARNED  # summary.json's policy is unchanged
    assert "not learned" in policy_table_text(policy)


def test_policy_show_and_report_say_not_learned(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT)
    db = tmp_path / "l.sqlite"
    assert main(["sim", "paper", "--config", str(cfg), "--db", str(db), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert "not learned" in capsys.readouterr().out
    assert main(["policy", "show", "--db", str(db), "--config", str(cfg)]) == 0
    assert "not learned" in capsys.readouterr().out
    report = (tmp_path / "o" / "report.md").read_text()
    assert "*not learned*" in report
    assert "![The learned policy beside Figure 8](policy.png)" in report
    assert (tmp_path / "o" / "policy.png").stat().st_size > 1000
    assert (tmp_path / "o" / "wellbeing.png").stat().st_size > 1000
