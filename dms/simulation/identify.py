"""``mini sim users --identify``: several users visit one robot in turns; faces tell them apart.

One fake robot on a simulated clock, one decision loop, one :class:`~dms.policy.PolicyBook`; the
simulated users (:class:`~dms.simulation.visits.Visits`) take turns in front of it, each wearing
their own photographed face on the fake camera. Nobody tells the loop who is there: the face
identifier (:mod:`dms.perception.identity`, the ``[identify]`` extra) looks at the rendered
colour frames, the vote (:mod:`dms.perception.vote`) decides over several of them and carries
the person along the position track, and the loop switches to that user's Q-table and learning
phase at the next decision boundary (:mod:`dms.user_switch`). Enrolled users are enrolled from
their photograph (what ``mini users enroll NAME PHOTO`` does); a visitor nobody enrolled becomes
``guest-N``, who starts in exploration.

Frames for the identifier: the simulation's detector reads one frame per tick (its settings are
adapted to that rate, :mod:`dms.simulation.perception`), so the identifier gets its own frames
between ticks, at its own rate (:class:`FaceSampler`, the runtime's ``idle``), as on the robot,
where the detector sees 30 frames a second and the identifier a few of them.

The result scores every decision against :meth:`Visits.in_front` (who was really there): per
user, the share of their decisions taken under their own Q-table.
"""

from __future__ import annotations

import random
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from dms.decisions import Decision
from dms.learning import QTable
from dms.loop import DmsLoop
from dms.params import DmsParams
from dms.perception import PerceptionParams
from dms.perception.face import FaceDetector
from dms.perception.identity import FaceEmbedder, Gallery, load_embedder
from dms.perception.vote import IdentityVote
from dms.policy import DEFAULT_USER, PolicyBook
from dms.runtime import Runtime
from dms.simulation.perception import render_scene
from dms.simulation.sources import make_simulated_source
from dms.simulation.visits import Visits
from dms.simulation.world import user_profile
from dms.user_position import UserPosition
from dms.user_switch import TabletAsk, UserSwitch
from hal_fakes.robot import fake_robot
from hal_fakes.sim_user import SimParams, SimulatedUser
from hal_fakes.world.faces import FACES, face_image, face_photo
from mini_hw.clock import SimulatedClock
from mini_hw.errors import HalError

FACE_ORDER = ("eileen_collins", "grace_hopper", "luciano")
"""Who wears which shipped face: the enrolled users first, then the guests."""

_FACE_VISIBLE = (UserPosition.FAR, UserPosition.SITTING, UserPosition.STANDING_UP)
"""Positions in which the person's face can be in the camera's view (not seated close, not absent)."""


NO_FACE_BACKOFF_S = 1.0
"""After a frame without a face, the next look comes this much later (a seated user's head is
out of view for the whole 10 s of the sitting transition)."""


SIMULATED_LOOK_CPU_S = 0.10
"""The CPU one look costs in a simulation (the identifier measured 0.10 s a look on this project's
2-core machine, ``docs/performance.md``), whatever the machine that runs the simulation."""


class ModelledLookCpu:
    """The vote's CPU meter in a simulation: each look costs ``per_look_s``.

    On the robot the vote meters a look with its thread's real CPU time and spaces the next one
    by cost / budget; measured here, that spacing, and so every later frame, guess and decision,
    would follow this machine's speed and load, and a seed would not give the same run on two
    machines. The vote reads the meter once before and once after each look
    (:meth:`IdentityVote.observe`), so every second reading adds one look's cost.
    """

    def __init__(self, per_look_s: float = SIMULATED_LOOK_CPU_S) -> None:
        self.per_look_s = per_look_s
        self._readings = 0

    def __call__(self) -> float:
        self._readings += 1
        return (self._readings // 2) * self.per_look_s


class FaceSampler:
    """Between ticks: a frame from the camera when the vote wants one, its faces, the vote.

    Only while the loop's tracked position says someone may show their face (far, or passing
    between far and near), and at the vote's own rate (:attr:`IdentityVote.wants_frame`)."""

    def __init__(self, camera: Any, detector: FaceDetector, vote: IdentityVote, loop: DmsLoop) -> None:
        self.camera = camera
        self.detector = detector
        self.vote = vote
        self.loop = loop
        self.frames = 0
        self.cpu_s = 0.0

    def run_until(self, until: float) -> None:
        clock = self.loop.clock
        every = max(self.vote.params.identify_every_s, NO_FACE_BACKOFF_S)
        while clock.now() < until and self.loop.position in _FACE_VISIBLE:
            now = clock.now()
            if not self.vote.wants_frame(now):
                due = self.vote.next_due
                if due >= until:
                    return
                clock.sleep(due - now)
                continue
            cpu = time.process_time()
            try:
                frame = self.camera.read(timeout=1.0)
            except HalError:
                return
            boxes = self.detector.detect(frame.color)
            self.vote.observe(frame.color, boxes, frame.timestamp)
            self.frames += 1
            self.cpu_s += time.process_time() - cpu
            if not boxes and clock.now() + every < until:
                clock.sleep(every)  # no face in view: look again at the identifier's rate
            elif not boxes:
                return


@dataclass
class IdentifyResult:
    """What ``mini sim users --identify`` reports."""

    users: list[str]
    """The visiting users (enrolled ones first, then the guests as the simulation names them)."""
    guests: list[str]
    """Visitors nobody enrolled (their simulation names)."""
    visits: dict[str, int]
    arrivals: dict[str, int]
    decisions: dict[str, int]
    """Per visiting user: decisions taken while they were (or last were) in front."""
    right: dict[str, int]
    """Of those, the ones taken under that user's own Q-table."""
    tables: dict[str, QTable]
    """Every Q-table of the run by user id (the loop's ids: a guest is ``guest-N``)."""
    phases: dict[str, str]
    loop_ids: dict[str, str]
    """Visiting user -> the user id the loop ended up using for them (a guest's ``guest-N``)."""
    simulated_s: float
    wall_s: float
    identified: int
    sampler_cpu_s: float
    switches: int
    unscored: int = 0
    """Decisions before anyone was ever in front (no right answer)."""
    decision_users: dict[str, int] = field(default_factory=dict)
    actions: dict[str, dict[str, int]] = field(default_factory=dict)
    """Per visiting user: how often each action was chosen while they were in front."""
    tablet_answers: int = 0
    """Who-are-you questions the tablet had answered."""

    def share(self, user: str) -> float:
        n = self.decisions.get(user, 0)
        return self.right.get(user, 0) / n if n else float("nan")


def enrol_photographs(embedder: FaceEmbedder, gallery: Gallery, people: dict[str, str]) -> None:
    """Enrol each ``user -> face`` from the shipped photograph (``mini users enroll NAME PHOTO``)."""
    for user, face in people.items():
        embedding = embedder.embed(face_image(face), face_photo(face).box)
        if embedding is None:
            raise ValueError(f"no usable face in the photograph {face_photo(face).path}")
        gallery.add(user, embedding)


def run_identify(
    params: DmsParams,
    sim: SimParams,
    profiles: Sequence[str],
    *,
    guests: Sequence[str] = (),
    seed: int = 0,
    turn_s: float = 1800.0,
    duration_s: float | None = None,
    perception: str = "oracle",
    perception_params: PerceptionParams | None = None,
    book: PolicyBook | None = None,
    embedder: FaceEmbedder | None = None,
) -> IdentifyResult:
    """Run the visits (module docstring). ``profiles``: the enrolled users (named after their
    profile); ``guests``: profiles of visitors nobody enrolled (named ``visitor-N`` in the
    simulation; the robot names them). ``duration_s`` defaults to every enrolled user's whole
    schedule (370 simulated minutes each with the paper's phases)."""
    from dms.simulation.sim import _derive

    names = list(profiles)
    visitors = [f"visitor-{i + 1}" for i in range(len(guests))]
    if len(set(names)) != len(names):
        raise ValueError(f"the profiles must differ, got {', '.join(names)}")
    if len(names) + len(visitors) > len(FACE_ORDER):
        raise ValueError(f"at most {len(FACE_ORDER)} visiting users (one per shipped face: {', '.join(FACES)})")
    pp = perception_params or PerceptionParams()
    embedder = embedder if embedder is not None else load_embedder(pp.identity)
    book = book if book is not None else PolicyBook(params)
    clock = SimulatedClock()
    robot = fake_robot(clock)
    robot.open()
    try:
        users = []
        for i, (name, profile) in enumerate([*zip(names, names, strict=True), *zip(visitors, guests, strict=True)]):
            user = SimulatedUser(robot, user_profile(sim, profile), seed=_derive(seed, "user", name), name=name,
                                 room_distance_m=sim.room_distance_m, seated_distance_m=sim.seated_distance_m,
                                 face=FACE_ORDER[i])  # fmt: skip
            users.append(user)
        attract = params.behaviours.get("attract_attention")
        for user in users:
            user.robot_utterances = frozenset(getattr(attract, "utterances", ()))
        visits = Visits(users, turn_s)
        source = make_simulated_source(perception, robot, visits, clock, confirm_s=params.confirm_s,
                                       perception_params=pp, frame_rate=1.0 / params.tick_s,
                                       seed=_derive(seed, "camera", "visits"))  # fmt: skip
        if perception == "oracle":
            render_scene(robot.camera, visits, seed=_derive(seed, "camera", "visits"))
        gallery = Gallery.for_embedder(embedder)
        enrol_photographs(embedder, gallery, {n: FACE_ORDER[i] for i, n in enumerate(names)})
        vote = IdentityVote(embedder, gallery, pp.identity.vote, taken=lambda n: n in book.users,
                            cpu_time=ModelledLookCpu())  # fmt: skip
        who = UserSwitch(vote, ask=TabletAsk(pp.identity.ask))
        decisions: list[Decision] = []
        loop = DmsLoop(robot, source, params, policies=book, user_id=DEFAULT_USER,
                       rng=random.Random(_derive(seed, "dms", "visits")), on_decision=decisions.append,
                       who=who)  # fmt: skip
        sampler = FaceSampler(robot.camera, FaceDetector(pp.face), vote, loop)
        if duration_s is None:
            duration_s = sum(p.duration_s for p in params.phases) * len(names + visitors)
        visits.start(clock.now())
        wall0 = time.perf_counter()
        start = clock.now()
        Runtime(loop, duration_s=duration_s, idle=sampler.run_until, before_tick=visits.update).run()
        loop.sync()
        loop.stop()
        wall = time.perf_counter() - wall0
        return _result(visits, decisions, book, names, visitors, vote, who, sampler, clock.now() - start, wall)
    finally:
        robot.close()


def _result(visits: Visits, decisions: list[Decision], book: PolicyBook, names: list[str], visitors: list[str],
            vote: IdentityVote, who: UserSwitch, sampler: FaceSampler, simulated_s: float,
            wall_s: float) -> IdentifyResult:  # fmt: skip
    everyone = names + visitors
    counts = dict.fromkeys(everyone, 0)
    right = dict.fromkeys(everyone, 0)
    under: dict[str, dict[str, int]] = {n: {} for n in everyone}
    actions: dict[str, dict[str, int]] = {n: {} for n in everyone}
    decision_users: dict[str, int] = {}
    unscored = 0
    for d in decisions:
        if d.action == "none":
            continue  # time without a dominant motivation: no decision taken
        decision_users[d.user_id] = decision_users.get(d.user_id, 0) + 1
        truth = visits.in_front(d.t_start)
        if truth is None:
            unscored += 1
            continue
        counts[truth] += 1
        actions[truth][d.action] = actions[truth].get(d.action, 0) + 1
        under[truth][d.user_id] = under[truth].get(d.user_id, 0) + 1
    # A visitor's right table is the one the robot made for them (their guest id): the id most of
    # their decisions were taken under, when it is a guest; an enrolled user's is their own name.
    loop_ids = {n: n for n in names}
    for v in visitors:
        ids = sorted(under[v].items(), key=lambda kv: -kv[1])
        guest = next((u for u, _ in ids if u.startswith("guest-")), None)
        loop_ids[v] = guest or "(none)"
    for n in everyone:
        right[n] = under[n].get(loop_ids[n], 0)
    return IdentifyResult(
        users=everyone, guests=visitors, visits=visits.visit_counts(), arrivals=dict(visits.arrivals),
        decisions=counts, right=right, tables={u.user_id: u.table for u in book},
        phases={u.user_id: u.schedule.phase.name for u in book}, loop_ids=loop_ids, simulated_s=simulated_s,
        wall_s=wall_s, identified=vote.identified, sampler_cpu_s=sampler.cpu_s, switches=who.switches,
        unscored=unscored, decision_users=decision_users, actions=actions,
        tablet_answers=who.ask.answers if who.ask is not None else 0,
    )  # fmt: skip
