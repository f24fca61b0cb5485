"""The face vote's CPU budget (``[perception.identity.vote] cpu_budget``) on a simulated clock and
a fake CPU meter: after a look that took C seconds of CPU the next look waits at least
C / cpu_budget seconds of the clock, whatever the frames, the faces, the costs and the tracked
position do (an absence that asks for a look "at once" included), so identification's share of
one core never exceeds the budget; and with the robot's measured cost (~0.1 s a look) the vote
still settles in three looks, keeps an unknown face unknown and makes it a guest."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

from dms.perception.face import Box
from dms.perception.identity import Gallery
from dms.perception.vote import IdentityVote
from dms.perception.vote_params import VoteParams
from dms.user_position import UserPosition
from mini_hw.params import FieldError
from tests.perception.test_vote import BOX, PEOPLE, PersonEmbedder, frame

FAR, ABSENT, NEAR = UserPosition.FAR, UserPosition.ABSENT, UserPosition.NEAR


class Meter:
    """A fake CPU clock: each embedding costs what :attr:`cost` says (seconds of CPU)."""

    def __init__(self) -> None:
        self.cpu = 0.0
        self.cost = 0.1

    def __call__(self) -> float:
        return self.cpu


class CostlyEmbedder(PersonEmbedder):
    """:class:`PersonEmbedder` whose every call spends ``meter.cost`` of the fake CPU."""

    def __init__(self, meter: Meter) -> None:
        self.meter = meter

    def embed(self, image_bgr: NDArray[np.uint8], box: Box) -> NDArray[np.float32] | None:
        self.meter.cpu += self.meter.cost
        return super().embed(image_bgr, box)


def make(meter: Meter, **params: float) -> IdentityVote:
    gallery = Gallery("person", 2, 0.3)
    for name in ("ana", "ben"):
        gallery.add(name, np.asarray(PEOPLE[name], dtype=np.float32))
    return IdentityVote(CostlyEmbedder(meter), gallery, VoteParams(**params), cpu_time=meter)  # type: ignore[arg-type]


def watch(vote: IdentityVote, meter: Meter, person: str | None, t0: float, seconds: float) -> list[tuple[float, float]]:
    """30 frames a second of ``person`` from ``t0``, the loop reading FAR each frame: the looks
    taken, as ``(time, CPU seconds)``."""
    looks = []
    for i in range(round(seconds * 30)):
        t = t0 + i / 30
        cpu = meter.cpu
        vote.observe(frame(person), BOX, t)
        if meter.cpu > cpu:
            looks.append((t, meter.cpu - cpu))
        vote.read_identity(t, FAR)
    return looks


STEP = st.tuples(
    st.floats(0.0, 0.5),  # seconds until the next frame
    st.floats(0.0, 0.6),  # CPU seconds this frame's look would cost
    st.sampled_from(["ana", "ben", "cleo", None]),  # whose face (None: no usable face)
    st.sampled_from([FAR, NEAR, ABSENT]),  # the tracked position the loop reads after it
    st.booleans(),  # a face box in the frame at all
)


@given(budget=st.floats(0.01, 1.0), every=st.floats(0.0, 2.0), steps=st.lists(STEP, min_size=1, max_size=200))
def test_whatever_happens_no_look_comes_before_the_last_one_s_cost_over_the_budget(
    budget: float, every: float, steps: list[tuple[float, float, str | None, UserPosition, bool]]
) -> None:
    meter = Meter()
    vote = make(meter, cpu_budget=budget, identify_every_s=every, recheck_every_s=every * 10,
                forget_after_s=1.0, guest_after_s=1.0)  # fmt: skip
    t = 0.0
    looks: list[tuple[float, float]] = []
    for dt, cost, who, position, has_face in steps:
        t += dt
        meter.cost = cost
        vote.observe(frame(who), BOX if has_face else [], t)
        if vote.identified + vote.unusable > len(looks):
            looks.append((t, cost))
        vote.read_identity(t, position)
        if looks:
            assert vote.next_due >= looks[-1][0] + looks[-1][1] / budget - 1e-9
    for (t0, c0), (t1, _) in zip(looks, looks[1:], strict=False):
        assert t1 - t0 >= c0 / budget - 1e-9, (t0, c0, t1)
    if len(looks) > 1:  # so over the run: CPU <= budget x the time, up to the last look's own cost
        span = looks[-1][0] - looks[0][0]
        assert sum(c for _, c in looks[:-1]) <= budget * span + 1e-6
    assert vote.cpu_s == pytest.approx(sum(c for _, c in looks))


def test_at_the_robot_s_cost_the_vote_settles_in_three_looks_a_second_apart_each() -> None:
    meter = Meter()
    meter.cost = 0.102  # one look on this machine, quiet (docs/performance.md)
    vote = make(meter)  # the defaults: identify_every_s 0.3, cpu_budget 0.10, 3 of 5 votes
    looks = watch(vote, meter, "ana", 0.0, 30.0)
    times = [t for t, _ in looks]
    assert times[:3] == pytest.approx([0.0, 31 / 30, 62 / 30])  # 1.02 s of clock per look: the next frame after
    assert vote.read_identity(30.0, FAR).user == "ana" and vote.settled
    assert times[3] == pytest.approx(62 / 30 + 15.0)  # settled: the recheck, 15 s later
    assert len(times) == 4
    share = sum(c for _, c in looks[:3]) / (times[3] - times[0])
    assert share <= 0.10
    fast = sum(c for _, c in looks[:2]) / (times[2] - times[0])  # while settling
    assert 0.09 < fast <= 0.10


def test_without_the_budget_the_same_faces_would_cost_a_third_of_a_core() -> None:
    meter = Meter()
    meter.cost = 0.102
    vote = make(meter, cpu_budget=1.0)  # 1.0: one whole core allowed, identify_every_s rules
    times = [t for t, _ in watch(vote, meter, "ana", 0.0, 1.0)]
    assert times == pytest.approx([0.0, 0.3, 0.6])  # the old rate: 0.102 / 0.3 = 34 % of a core


def test_an_unknown_face_stays_unknown_and_becomes_a_guest_on_time_within_the_budget() -> None:
    meter = Meter()
    meter.cost = 0.113  # one look at load ~20 (docs/performance.md)
    vote = make(meter, guest_after_s=10.0)
    looks = watch(vote, meter, "cleo", 0.0, 9.9)
    assert vote.read_identity(9.9, FAR).user is None and vote.last.state == "unknown"
    assert all(t1 - t0 >= 1.13 - 1e-9 for (t0, _), (t1, _) in zip(looks, looks[1:], strict=False))
    assert vote.read_identity(10.0, NEAR).user == "guest-1"


def test_a_look_at_once_after_an_absence_still_waits_for_the_budget() -> None:
    meter = Meter()
    meter.cost = 0.2
    vote = make(meter)
    vote.observe(frame("ana"), BOX, 0.0)
    vote.read_identity(0.1, ABSENT)  # the person stepped out: "whoever comes next at once"
    assert vote.next_due == pytest.approx(2.0)  # 0.2 s of CPU / 0.10
    assert vote.observe(frame("ben"), BOX, 0.5) is None and vote.identified == 1
    assert vote.observe(frame("ben"), BOX, 2.0) is not None


def test_the_budget_s_range_is_checked() -> None:
    for bad in (0.0, -0.1, 1.5):
        with pytest.raises(FieldError, match="cpu_budget"):
            VoteParams(cpu_budget=bad)
