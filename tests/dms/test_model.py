"""Property tests of every invariant the paper states (sections 4, 6.1, 6.2, 6.3)."""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from dms.learning import QTable, boltzmann_choice, boltzmann_probabilities, q_update
from dms.model import Drive, dominant_index, motivation_intensity, stimulus_for, wellbeing, wellbeing_pct
from dms.params import DmsParams, InnateValue, LearningParams, paper_drives
from dms.simulation.testing import loop_machine
from dms.testing import (
    DriveMachine,
    dms_params,
    drive_machine,
    drive_params,
    finite_q,
    temperatures,
    time_steps,
)

INTERACTION, REST = paper_drives()


# -- drives (Table 2) --------------------------------------------------------------------------
def test_paper_values_are_the_defaults() -> None:
    p = DmsParams()
    i, r = p.drives
    assert (i.name, i.motivation, i.maximum, i.rise_per_s, i.satisfaction_s, i.activation_level) == (
        "interaction", "social", 90.0, 0.2, 60.0, 20.0)  # fmt: skip
    assert (r.name, r.motivation, r.maximum, r.rise_per_s, r.fall_per_s, r.satisfaction_s, r.activation_level) == (
        "rest", "relax", 100.0, 0.16, 0.48, 10.0, 10.0)  # fmt: skip
    assert i.stimulus == r.stimulus == 5.0
    assert (i.stimulus_when, r.stimulus_when) == ("user_present", "user_absent")
    assert [(ph.name, ph.duration_min, ph.alpha, ph.temperature) for ph in p.phases] == [
        ("exploration_1", 180.0, 0.8, 100.0), ("exploration_2", 90.0, 0.45, 100.0),
        ("exploration_3", 60.0, 0.1, 100.0), ("exploitation", 40.0, 0.0, 0.1)]  # fmt: skip
    assert p.learning.gamma == 0.8
    assert p.behaviours.sleep.max_s == 60.0
    assert p.wellbeing_ideal == 190.0


def test_interaction_follows_figure_5() -> None:
    d = Drive(INTERACTION, 0.0)
    # [a, b): satisfaction time at the start, then +1 point / 5 s, saturating at 90.
    for t in range(1, 61):
        assert d.advance(float(t), 1.0) == 0.0
    d.advance(65.0, 5.0)
    assert d.value == pytest.approx(1.0)
    d.advance(65.0 + 5 * 89, 5 * 89)
    assert d.value == pytest.approx(90.0)
    d.advance(10_000.0, 10_000.0 - 510.0)
    assert d.value == 90.0


def test_rest_falls_three_times_faster_while_sleeping() -> None:
    d = Drive(REST, 0.0)
    d.advance(10.0 + 62.5, 72.5)
    assert d.value == pytest.approx(10.0)
    d.advance(72.5 + 5.0, 5.0, lowering=True)
    assert d.value == pytest.approx(10.0 - 2.4)
    # Sleeping 60 s lowers Rest by 28.8 points at most (Table 3), and never below 0.
    d.set(50.0, 0.0)
    d.advance(200.0, 60.0, lowering=True)
    assert d.value == pytest.approx(50.0 - 28.8)
    d.advance(260.0, 60.0, lowering=True)
    assert d.value == 0.0
    # Satisfied completely: 10 s at 0 before it rises again.
    d.advance(270.0, 10.0)
    assert d.value == 0.0
    d.advance(275.0, 5.0)
    assert d.value == pytest.approx(0.8)


def test_levels_are_reached_on_the_tick_the_rates_say() -> None:
    """Ticked once a second, Interaction is exactly 20 (its activation level) 100 s after its
    satisfaction time, not 20 - 4e-14 (which delays the Social motivation by one tick after
    every game); Rest ticked through a nap and a rise has no drift either."""
    d = Drive(INTERACTION, 0.0)
    for t in range(1, 160):
        d.advance(float(t), 1.0)
        assert d.value < 20.0
    d.advance(160.0, 1.0)
    assert d.value == 20.0 and motivation_intensity(d.value, 20.0, 5.0) == 25.0
    d.satiate(600.0)
    for t in range(601, 761):
        d.advance(float(t), 1.0)
    assert d.value == 20.0
    r = Drive(REST, 0.0)
    r.set(50.0, 0.0)
    for t in range(1, 61):
        r.advance(float(t), 1.0, lowering=True)
    assert r.value == pytest.approx(50.0 - 28.8, abs=1e-12)
    for t in range(61, 301):  # 240 s of rise: +38.4
        r.advance(float(t), 1.0)
    assert r.value == pytest.approx(50.0 - 28.8 + 38.4, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(drive_params(), st.lists(st.tuples(time_steps, st.booleans()), max_size=30))
def test_drive_stays_in_range(params, steps) -> None:  # type: ignore[no-untyped-def]
    d = Drive(params, 0.0)
    t = 0.0
    for dt, lowering in steps:
        t += dt
        d.advance(t, dt, lowering and params.lowered_by is not None)
        assert 0.0 <= d.value <= params.maximum


@settings(max_examples=60, deadline=None)
@given(drive_params(), st.floats(0.0, 1000.0), st.lists(time_steps, min_size=1, max_size=20))
def test_satiated_drive_holds_zero_for_its_satisfaction_time(params, t0, steps) -> None:  # type: ignore[no-untyped-def]
    d = Drive(params, 0.0)
    d.advance(t0, t0)
    d.satiate(t0)
    t = t0
    for dt in steps:
        t += dt
        d.advance(t, dt)
        if t <= t0 + params.satisfaction_s:
            assert d.value == 0.0
        else:
            expected = min(params.maximum, params.rise_per_s * (t - t0 - params.satisfaction_s))
            assert d.value == pytest.approx(expected, rel=1e-9, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(drive_params(), st.floats(0.0, 1.0), time_steps)
def test_rise_and_fall_rates(params, frac, dt) -> None:  # type: ignore[no-untyped-def]
    d = Drive(params, 0.0)
    start = params.maximum * frac
    d.set(start, hold_until=-1.0)
    d.advance(dt, dt)
    assert d.value == pytest.approx(min(params.maximum, start + params.rise_per_s * dt), rel=1e-9, abs=1e-9)
    if params.lowered_by is not None:
        d.set(start, hold_until=-1.0)
        d.advance(2 * dt, dt, lowering=True)
        assert d.value == pytest.approx(max(0.0, start - params.fall_per_s * dt), rel=1e-9, abs=1e-9)


def test_bad_drive_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match="maximum"):
        Drive(INTERACTION.__class__(**{**INTERACTION.__dict__, "maximum": -1.0}))
    with pytest.raises(ValueError, match="fall_points"):
        REST.__class__(**{**REST.__dict__, "fall_points": 0.0, "lowered_by": "sleep"})
    with pytest.raises(ValueError, match="lowered by sleep but its fall_points is 0"):  # sleep's registration
        DmsParams(drives=(INTERACTION, REST.__class__(**{**REST.__dict__, "fall_points": 0.0})))
    with pytest.raises(ValueError, match="lowered_by"):
        REST.__class__(**{**REST.__dict__, "lowered_by": "dance"})
    with pytest.raises(ValueError, match="outside"):
        Drive(REST).set(101.0, 0.0)


# -- motivations (Equation (1)) and dominance ------------------------------------------------------
@settings(max_examples=100)
@given(st.floats(0, 200), st.floats(0, 200), st.floats(-50, 50))
def test_motivation_formula(d, level, w) -> None:  # type: ignore[no-untyped-def]
    m = motivation_intensity(d, level, w)
    assert m == (0.0 if d < level else d + w)


@given(st.booleans())
def test_stimuli_of_the_paper(present) -> None:  # type: ignore[no-untyped-def]
    assert stimulus_for(INTERACTION, present) == (5.0 if present else 0.0)
    assert stimulus_for(REST, present) == (0.0 if present else 5.0)


@settings(max_examples=100)
@given(st.lists(st.tuples(st.floats(0, 100), st.floats(0, 100), st.floats(0, 20)), min_size=1, max_size=5))
def test_dominant_is_the_highest_active_motivation(rows) -> None:  # type: ignore[no-untyped-def]
    drives = [r[0] for r in rows]
    levels = [r[1] for r in rows]
    ms = [motivation_intensity(d, lv, w) for d, lv, w in rows]
    dom = dominant_index(drives, levels, ms)
    active = [i for i in range(len(rows)) if drives[i] >= levels[i]]
    if not active:
        assert dom is None
    else:
        assert dom is not None and dom in active
        assert ms[dom] == max(ms[i] for i in active)
        assert dom == min(i for i in active if ms[i] == ms[dom])  # ties: first declared


def test_dominance_examples_from_the_paper() -> None:
    # Interaction 30 (+5, a user is there) beats Rest 32 only with the stimulus.
    assert dominant_index([30, 32], [20, 10], [35, 32]) == 0
    # Below both activation levels: no dominant motivation, a pleasant state.
    assert dominant_index([19.9, 9.9], [20, 10], [0, 0]) is None


# -- wellbeing (Equation (2)) --------------------------------------------------------------------
@settings(max_examples=100)
@given(st.floats(0, 90), st.floats(0, 100))
def test_wellbeing_identity(i, r) -> None:  # type: ignore[no-untyped-def]
    ideal = DmsParams().wellbeing_ideal
    assert wellbeing([i, r], ideal) == pytest.approx(190.0 - i - r)
    pct = wellbeing_pct([i, r], ideal)
    assert 0.0 <= pct <= 100.0
    assert pct == pytest.approx(100.0 * (190.0 - i - r) / 190.0)
    assert wellbeing_pct([0, 0], ideal) == 100.0 and wellbeing_pct([90, 100], ideal) == 0.0


# -- Boltzmann selection ---------------------------------------------------------------------------
@settings(max_examples=150)
@given(st.lists(finite_q, min_size=1, max_size=6), temperatures)
def test_boltzmann_probabilities_are_a_distribution(qs, t) -> None:  # type: ignore[no-untyped-def]
    p = boltzmann_probabilities(qs, t)
    assert all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in p)
    assert math.fsum(p) == pytest.approx(1.0)
    best = max(range(len(qs)), key=lambda i: qs[i])
    assert p[best] == max(p) and p[best] >= 1.0 / len(qs) - 1e-12


@settings(max_examples=150)
@given(finite_q, finite_q, st.floats(1.0, 1e3))
def test_boltzmann_ratio(q1, q2, t) -> None:  # type: ignore[no-untyped-def]
    assume(abs(q1 - q2) / t < 300)
    p = boltzmann_probabilities([q1, q2], t)
    assert p[0] / p[1] == pytest.approx(math.exp((q1 - q2) / t), rel=1e-9)


@settings(max_examples=50)
@given(st.floats(100.0, 5000.0), finite_q)
def test_boltzmann_is_stable_at_exploitation_temperature(diff, base) -> None:  # type: ignore[no-untyped-def]
    """T = 0.1 with Q differences in the hundreds: exp(1000) would overflow without log-sum-exp."""
    p = boltzmann_probabilities([base, base + diff, base - diff], 0.1)
    assert p == [0.0, 1.0, 0.0] or (p[1] == pytest.approx(1.0) and p[0] < 1e-300)
    assert boltzmann_choice([base, base + diff], 0.1, random.Random(0)) == 1


def test_boltzmann_at_high_temperature_is_nearly_uniform() -> None:
    p = boltzmann_probabilities([10.0, 0.0, -10.0], 100.0)
    assert max(p) - min(p) < 0.07
    rng = random.Random(1)
    counts = [0, 0, 0]
    for _ in range(3000):
        counts[boltzmann_choice([10.0, 0.0, -10.0], 100.0, rng)] += 1
    for c, pi in zip(counts, p, strict=True):
        assert abs(c / 3000 - pi) < 0.04


def test_boltzmann_rejects_bad_input() -> None:
    with pytest.raises(ValueError):
        boltzmann_probabilities([], 1.0)
    with pytest.raises(ValueError):
        boltzmann_probabilities([1.0], 0.0)


# -- the Q update -----------------------------------------------------------------------------------
@settings(max_examples=150)
@given(finite_q, finite_q, finite_q, st.floats(0, 1), st.floats(0, 1))
def test_q_update_formula(q, r, v, alpha, gamma) -> None:  # type: ignore[no-untyped-def]
    new = q_update(q, r, v, alpha, gamma)
    assert new == pytest.approx(q + alpha * (r + gamma * v - q), abs=1e-6)
    assert q_update(q, r, v, 0.0, gamma) == q  # exploitation: learning blocked
    assert q_update(q, r, v, 1.0, gamma) == pytest.approx(r + gamma * v, abs=1e-6)


def test_q_table_allows_play_only_when_near_and_starts_equal() -> None:
    t = QTable(("social", "relax"))
    for m in ("social", "relax"):
        for p in ("absent", "far", "sitting", "standing_up"):
            assert t.allowed(m, p) == ("attract_attention", "sleep")
        assert "play_game" in t.allowed(m, "near")
    assert {q for *_, q, _ in t.items()} == {0.0}
    with pytest.raises(KeyError):
        t.q("social", "far", "play_game")


def test_q_table_update_uses_the_best_next_value() -> None:
    t = QTable(("social", "relax"))
    t.set("social", "near", "play_game", 40.0)
    q = t.update(("social", "far"), "attract_attention", -2.0, ("social", "near"), alpha=0.5)
    assert q == pytest.approx(0.5 * (-2.0 + 0.8 * 40.0))
    assert t.visits("social", "far", "attract_attention") == 1
    # A next state without a dominant motivation bootstraps from the learned idle value.
    t.set("none", "near", "none", 10.0)
    q2 = t.update(("relax", "near"), "sleep", 5.0, (None, "near"), alpha=1.0)
    assert q2 == pytest.approx(5.0 + 0.8 * 10.0)
    zero = QTable(("social", "relax"), LearningParams(no_dominant="zero", no_dominant_value=0.0))
    assert zero.update(("relax", "near"), "sleep", 5.0, (None, "near"), alpha=1.0) == pytest.approx(5.0)


def test_innate_behaviours_set_initial_values() -> None:
    learning = LearningParams(innate=(InnateValue("relax", "*", "sleep", 50.0),))
    t = QTable(("social", "relax"), learning)
    assert all(t.best_action("relax", p) == "sleep" for p in ("absent", "far", "near"))
    assert t.q("social", "far", "sleep") == 0.0
    with pytest.raises(ValueError, match="not allowed"):
        QTable(("social",), LearningParams(innate=(InnateValue("social", "far", "play_game", 1.0),)))


# -- the stateful machine, on the paper's parameters and on drawn ones ---------------------------------
TestPaperDrives = drive_machine(DmsParams()).TestCase
TestPaperDrives.settings = settings(max_examples=30, stateful_step_count=30, deadline=None)


@settings(max_examples=15, deadline=None)
@given(dms_params())
def test_machine_on_drawn_parameters(params) -> None:  # type: ignore[no-untyped-def]
    machine = drive_machine(params)()
    rng = random.Random(0)
    for _ in range(25):
        machine.advance(rng.uniform(0, 60), rng.choice([None, "sleep", "play_game"]))
        machine.ranges()
        machine.motivations_and_dominance()
        machine.wellbeing_identity()
    assert isinstance(machine, DriveMachine)


# -- the whole loop on the fakes, stateful ---------------------------------------------------------
TestLoop = loop_machine(DmsParams()).TestCase
TestLoop.settings = settings(max_examples=12, stateful_step_count=25, deadline=None)
