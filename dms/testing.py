"""Hypothesis strategies and a stateful test of the paper's invariants, for your own parameters.

Requires Hypothesis (the ``test`` extra). :class:`DriveMachine` checks the model alone (the
whole loop on the fake robot is :class:`dms.simulation.testing.LoopMachine`). Point it at your
drives::

    from dms.testing import drive_machine
    from dms.params import DmsParams

    TestMyDrives = drive_machine(DmsParams(drives=my_drives)).TestCase

or let Hypothesis draw the parameters too (:func:`dms_params`). The machine advances the drives by
random time steps with or without the lowering action, satiates them at random moments (one
drive, or those a completed action resets) and checks
after every step what the paper states (sections 4 and 6.1.1):

- every drive stays within ``[0, maximum]``;
- a drive satiated at ``t`` stays at 0 until ``t + satisfaction_s``;
- it rises at exactly ``rise_points / rise_period_s`` per second (until its maximum) and falls at
  ``fall_points / rise_period_s`` while its lowering action runs (until 0);
- ``M = 0`` when ``D < L``, else ``M = D + w`` (Equation (1));
- the dominant motivation is the highest active one, none when no drive is active;
- ``Wb = Wb_ideal - sum(D)`` and the percentage is within ``[0, 100]`` (Equation (2)).
"""

from __future__ import annotations

import math
from typing import Any

from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from dms.behaviours import action_names
from dms.model import Homeostasis, dominant_index, motivation_intensity, stimulus_for, wellbeing, wellbeing_pct
from dms.params import DmsParams, DriveParams

TOL = 1e-6

finite_q = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)
"""Q values as they occur (rewards of at most a few hundred points accumulate to this range)."""

temperatures = st.floats(min_value=0.01, max_value=1e3, allow_nan=False, allow_infinity=False)


@st.composite
def drive_params(draw: st.DrawFn, name: str | None = None, motivation: str | None = None) -> DriveParams:
    """A valid :class:`DriveParams` (optionally with a fixed name and motivation)."""
    idx = draw(st.integers(0, 10_000))
    maximum = draw(st.floats(1.0, 500.0))
    lowered = draw(st.sampled_from([None, "sleep"]))
    reset = draw(st.sampled_from([None, "play_game"]))
    return DriveParams(
        name=name or f"drive{idx}",
        motivation=motivation or f"motivation{idx}",
        maximum=maximum,
        rise_points=draw(st.floats(0.0, 10.0)),
        rise_period_s=draw(st.floats(0.5, 60.0)),
        satisfaction_s=draw(st.floats(0.0, 300.0)),
        activation_level=draw(st.floats(0.0, maximum)),
        stimulus=draw(st.floats(0.0, 20.0)),
        stimulus_when=draw(st.sampled_from(["user_present", "user_absent", "never"])),
        reset_by=reset,
        lowered_by=lowered,
        fall_points=draw(st.floats(0.1, 20.0)) if lowered else 0.0,
    )


@st.composite
def dms_params(draw: st.DrawFn, max_drives: int = 3) -> DmsParams:
    """A valid :class:`DmsParams` with 1..``max_drives`` drives of distinct names."""
    n = draw(st.integers(1, max_drives))
    drives = tuple(draw(drive_params(name=f"d{i}", motivation=f"m{i}")) for i in range(n))
    return DmsParams(drives=drives)


time_steps = st.floats(min_value=0.0, max_value=120.0, allow_nan=False, allow_infinity=False)


class DriveMachine(RuleBasedStateMachine):
    """Stateful check of the drive/motivation/wellbeing invariants for ``params`` (set it in a
    subclass, or build one with :func:`drive_machine`)."""

    params: DmsParams = DmsParams()

    def __init__(self) -> None:
        super().__init__()
        self.now = 0.0
        self.body = Homeostasis(self.params, self.now)
        """What the decision loop runs; the paper's equations (:mod:`dms.model`'s functions) check it."""
        self.drives = self.body.drives
        self.user_present = False

    @rule(dt=time_steps, lowering=st.sampled_from([None, *action_names()]))
    def advance(self, dt: float, lowering: str | None) -> None:
        before = [(d.value, d.hold_until) for d in self.drives]
        start = self.now
        self.now += dt
        values = self.body.advance(self.now, dt, lowering)
        for i, (drive, (value, hold)) in enumerate(zip(self.drives, before, strict=True)):
            p = drive.params
            low = lowering is not None and lowering in self.params.lowered_by(i)
            new = values[i]
            assert new == drive.value
            if low:
                expected = max(0.0, value - p.fall_per_s * dt)
                assert math.isclose(new, expected, abs_tol=TOL), (p.name, new, expected)
            else:
                rising = max(0.0, self.now - max(start, hold))
                expected = min(p.maximum, value + p.rise_per_s * rising)
                assert math.isclose(new, expected, rel_tol=1e-9, abs_tol=TOL), (p.name, new, expected)
                if self.now <= hold:
                    assert new == value, f"{p.name} rose during its satisfaction time"

    @rule(data=st.data())
    def satiate(self, data: Any) -> None:
        drive = data.draw(st.sampled_from(self.drives))
        drive.satiate(self.now)
        assert drive.value == 0.0
        assert drive.hold_until == self.now + drive.params.satisfaction_s

    @rule(action=st.sampled_from(action_names()))
    def complete(self, action: str) -> None:
        """``action`` completed: exactly the drives it resets go to 0 and hold there."""
        before = [d.value for d in self.drives]
        values = list(before)
        self.body.satiate(action, self.now, values)
        for i, drive in enumerate(self.drives):
            if action in self.params.satiated_by(i):
                assert drive.value == values[i] == 0.0 and drive.hold_until == self.now + drive.params.satisfaction_s
            else:
                assert drive.value == values[i] == before[i], (drive, action)

    @rule(present=st.booleans())
    def user(self, present: bool) -> None:
        self.user_present = present

    @invariant()
    def ranges(self) -> None:
        for d in self.drives:
            assert 0.0 <= d.value <= d.params.maximum, d

    @invariant()
    def motivations_and_dominance(self) -> None:
        values = [d.value for d in self.drives]
        levels = [d.params.activation_level for d in self.drives]
        ms = []
        for d in self.drives:
            w = stimulus_for(d.params, self.user_present)
            m = motivation_intensity(d.value, d.params.activation_level, w)
            assert m == (0.0 if d.value < d.params.activation_level else d.value + w)
            ms.append(m)
        dom = dominant_index(values, levels, ms)
        active = [i for i in range(len(values)) if values[i] >= levels[i]]
        if not active:
            assert dom is None
        else:
            assert dom in active
            assert all(ms[dom] >= ms[i] for i in active)
        shipped, dominant = self.body.motivate(values, self.user_present)
        assert list(shipped) == ms, (shipped, ms)
        assert dominant == (None if dom is None else self.params.motivations[dom]), (dominant, dom)

    @invariant()
    def wellbeing_identity(self) -> None:
        values = [d.value for d in self.drives]
        ideal = self.params.wellbeing_ideal
        assert math.isclose(wellbeing(values, ideal), ideal - sum(values))
        pct = wellbeing_pct(values, ideal)
        assert -TOL <= pct <= 100.0 + TOL
        assert math.isclose(pct, 100.0 * wellbeing(values, ideal) / ideal, abs_tol=TOL)
        assert self.body.wellbeing(values) == wellbeing(values, ideal)
        assert math.isclose(self.body.wellbeing_pct(values), pct, abs_tol=TOL)


def drive_machine(params: DmsParams) -> type[DriveMachine]:
    """A :class:`DriveMachine` subclass checking ``params`` (use its ``.TestCase`` in pytest)."""
    return type("DriveMachineFor", (DriveMachine,), {"params": params})
