"""The soak's decision-rate comparison (benchmarks/soak_rate.py): the loop's pace for the same
decisions is told apart from the mix of behaviours the learner happened to choose."""

from __future__ import annotations

import math

from benchmarks.soak_rate import Ended, RateComparison, decisions_ended


def spans(pattern: list[str], times: dict[str, float], n: int, start: float = 0.0) -> list[list[Ended]]:
    """``n`` spans, each the decisions ``pattern`` one after the other, each taking ``times[action]``."""
    out = []
    for k in range(n):
        t = start + 100.0 * k
        span = []
        for action in pattern:
            t += times[action]
            span.append(Ended(t, t, action))
        out.append(span)
    return out


def comparison(lost: list[list[Ended]], control: list[list[Ended]], seconds: float = 10.0) -> RateComparison:
    return RateComparison(lost, control, [seconds] * len(lost), [seconds] * len(control))


PACE = {"sleep": 0.2, "attract_attention": 0.8}


def test_the_same_pace_with_another_mix_is_an_unchanged_loop() -> None:
    # The control chose Sleep (0.2 s) more often: a higher rate, the same loop.
    lost = spans(["sleep", "attract_attention"] * 5, PACE, 7)
    control = spans(["sleep", "sleep", "attract_attention"] * 4, PACE, 8)
    rate = comparison(lost, control)
    assert math.isclose(rate.pace_ratio, 1.0)
    assert rate.pace_unchanged


def test_a_slower_loop_is_a_changed_pace_whatever_the_mix() -> None:
    lost = spans(["sleep", "attract_attention"] * 5, {a: 1.3 * t for a, t in PACE.items()}, 7)
    control = spans(["sleep", "attract_attention"] * 5, PACE, 8)
    rate = comparison(lost, control)
    assert math.isclose(rate.pace_ratio, 1.3)
    assert not rate.pace_unchanged and not rate.unchanged
    assert "NOT within" in "\n".join(rate.lines())


def test_a_rate_difference_beyond_the_tolerance_and_the_noise_is_a_change() -> None:
    # Every span alike (no noise), 10 decisions against 13: -23 %, infinitely many standard errors.
    lost = comparison(spans(["sleep"] * 10, PACE, 7), spans(["sleep"] * 13, PACE, 8))
    assert not lost.rate_consistent and not lost.unchanged
    assert lost.rate_lost == 1.0 and lost.rate_control == 1.3


def test_a_rate_difference_within_the_noise_of_the_spans_is_consistent() -> None:
    # Spans of 4 or 20 decisions in both, the 4s more often with the bus down: a 22 % lower mean
    # rate, but apart by under 1 standard error (the spans' own spread).
    lost = [s for k in range(7) for s in spans(["sleep"] * (20 if k % 2 else 4), PACE, 1, 100.0 * k)]
    control = [s for k in range(8) for s in spans(["sleep"] * (4 if k in (0, 4, 6) else 20), PACE, 1, 1e3 + 100.0 * k)]
    rate = comparison(lost, control)
    assert abs(rate.rate_lost / rate.rate_control - 1) > 0.2
    assert abs(rate.difference_in_se) < 2.0 and rate.rate_consistent


def test_the_decisions_come_from_the_loops_own_line() -> None:
    lines = [
        (5.0, "2026-12-18 00:01:02,003 DEBUG t=12.250 dms.loop: t=21144.8 user=soak sleep in (relax, absent) "
              "ended (slept): reward -31.37, next (social, absent), Q=-25.09"),
        (5.1, "2026-12-18 00:01:02,103 DEBUG t=12.350 dms.loop: t=21144.9 user=soak none in (none, absent) ended "
              "(a motivation became dominant): reward -27.22, next (relax, absent), Q=-21.78"),
        (5.2, "2026-12-18 00:01:02,203 DEBUG t=12.450 dms.loop: t=21145.0 user=other sleep in (relax, absent) "
              "ended (slept): reward 0, next (relax, absent), Q=0"),
        (5.3, "2026-12-18 00:01:02,303 INFO t=12.550 dms.service.keeper: committed user=soak decisions=3"),
    ]  # fmt: skip
    assert decisions_ended(lines, "soak") == [Ended(5.0, 12.25, "sleep")]
