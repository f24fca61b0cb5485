"""Who is in front, over time: a vote over several frames, carried while the same person stays.

One frame's identification is not enough (a blurred frame, a face turned half away, a far face of
few pixels), and on Mini the face leaves the camera's view when the user sits at the table (the
paper's Figure 2), so the robot sees the face only while the user is far or approaching.
:class:`IdentityVote` therefore

- **identifies a face a few times a second** (``identify_every_s``), not every frame, and once a
  person is identified only every ``recheck_every_s``; and **never above its CPU budget**
  (``cpu_budget``, a share of one core): each look's own CPU time is measured (the thread's
  time, around the embedder and the lookup) and the next look waits at least cost / budget
  seconds on the clock, so the share holds on any machine, loaded or not (a slower one simply
  looks less often);
- **votes**: a name is the person's when at least ``min_votes`` of the last ``window`` guesses
  say it and no other answer has as many;
- **carries the identity along the position track**: the tracked user position (far, sitting,
  near, standing up) says the same person is still in front, so the identity holds while no face
  is visible; only ``forget_after_s`` of nobody in front ends the person (a later face is then
  identified afresh);
- makes an **unknown face that stays** (``min_votes`` unknown guesses in the window and
  ``guest_after_s`` since the first) a new anonymous user ``guest-N``: its embeddings are enrolled
  in the gallery under that name (and handed to ``on_enrol`` to be stored), so the same guest is
  recognised at the next visit;
- lets an outside answer win (:meth:`IdentityVote.confirm`: the tablet's "Are you Ana?"): the
  camera no longer changes that person's identity until the track ends.

:meth:`IdentityVote.observe` takes a frame and the face boxes the detector found (the camera
detector calls it for each frame it processes); :meth:`IdentityVote.read_identity` is called by
the decision loop once per tick with the tracked position and returns the
:class:`IdentityEstimate` the loop switches users on (at a decision boundary: :mod:`dms.loop`).
Every time is the injected clock's, so a simulation runs on its own clock; only the spacing of
looks also follows the CPU each look took (``cpu_time``, :func:`time.thread_time` by default: CPU
time is no clock's business), as it does on the robot.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from dms.perception.face import Box
from dms.perception.identity import FaceEmbedder, Gallery, IdentityGuess
from dms.perception.vote_params import VoteParams
from dms.user_position import UserPosition
from mini_hw.device import DeviceHealth

GUEST_PREFIX = "guest-"
"""Anonymous users are ``guest-1``, ``guest-2``..."""

STATES = ("nobody", "identifying", "identified", "unknown")
"""What :attr:`IdentityEstimate.state` may be: nobody in front; someone, not yet told apart;
someone identified (or confirmed, or made a guest); someone whose face says nobody enrolled and
who is not (yet) a guest."""

SOURCES = ("", "camera", "guest", "tablet")
"""Where an identity came from: none, the camera's vote, a new guest, the tablet's answer."""


@dataclass(frozen=True)
class IdentityEstimate:
    """What the decision loop reads of who is in front at one tick (and what a recording keeps).

    ``user`` is the user id to decide for (None: nobody identified); ``source`` where it came from
    (:data:`SOURCES`); ``state`` one of :data:`STATES`; ``nearest``/``distance`` the last guess's
    nearest enrolled user; ``votes`` how many of the ``guesses`` in the window say ``user``.
    """

    user: str | None = None
    source: str = ""
    state: str = "nobody"
    nearest: str | None = None
    distance: float | None = None
    votes: int = 0
    guesses: int = 0

    def as_message(self) -> dict[str, Any]:
        """The JSON form (``/perception/identity``)."""
        return {"user": self.user, "source": self.source, "state": self.state, "nearest": self.nearest,
                "distance": self.distance, "votes": self.votes, "guesses": self.guesses}  # fmt: skip

    @classmethod
    def from_message(cls, message: dict[str, Any]) -> IdentityEstimate:
        """The estimate of a recorded message (``ValueError`` when it is not one)."""
        user, source, state = message.get("user"), message.get("source", ""), message.get("state")
        nearest, distance = message.get("nearest"), message.get("distance")
        votes, guesses = message.get("votes", 0), message.get("guesses", 0)
        if not (user is None or (isinstance(user, str) and user)):
            raise ValueError(f"identity user must be a non-empty text or null, got {user!r}")
        if source not in SOURCES or state not in STATES:
            raise ValueError(f"identity source/state must be one of {SOURCES}/{STATES}, got {source!r}/{state!r}")
        if not (nearest is None or isinstance(nearest, str)):
            raise ValueError(f"identity nearest must be a text or null, got {nearest!r}")
        if not (distance is None or (isinstance(distance, int | float) and not isinstance(distance, bool))):
            raise ValueError(f"identity distance must be a number or null, got {distance!r}")
        if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in (votes, guesses)):
            raise ValueError(f"identity votes/guesses must be whole numbers >= 0, got {votes!r}/{guesses!r}")
        return cls(user, source, state, nearest, None if distance is None else float(distance), votes, guesses)


class IdentitySource(Protocol):
    """What the decision loop asks once per tick: who is in front (:class:`IdentityVote` on the
    robot and in simulations, the recorded estimates in ``mini replay``)."""

    def read_identity(self, now: float, position: UserPosition) -> IdentityEstimate: ...

    def confirm(self, user: str, now: float) -> None:
        """An outside answer (the tablet) says the person in front is ``user``: it wins."""
        ...

    def new_guest(self, now: float) -> str:
        """The person says they are none of the enrolled users: make them a guest now."""
        ...

    def enrolled(self) -> list[str]:
        """The enrolled users' names (what the tablet offers when the camera cannot tell)."""
        ...


def guest_name(taken: Callable[[str], bool]) -> str:
    """The first ``guest-N`` (N = 1, 2, ...) that ``taken`` says is free."""
    n = 1
    while taken(f"{GUEST_PREFIX}{n}"):
        n += 1
    return f"{GUEST_PREFIX}{n}"


def largest(boxes: Sequence[Box]) -> Box:
    """The nearest face (the largest box): the person who is in front."""
    return max(boxes, key=lambda b: b[2] * b[3])


class IdentityVote:
    """The vote, the carried identity and the guests (see the module docstring).

    ``embedder`` and ``gallery`` are the identifier's (:mod:`dms.perception.identity`);
    ``taken(name)`` says whether a user id is in use (the learning database's users), so a new
    guest never takes a name that has a Q-table; ``on_enrol(name, embeddings)`` stores the
    embeddings enrolled for a guest or a confirmed user (the learning database); ``cpu_time()``
    is the CPU meter each look is measured with (seconds of this thread's CPU; a test gives a
    fake one).
    """

    def __init__(
        self,
        embedder: FaceEmbedder,
        gallery: Gallery,
        params: VoteParams | None = None,
        *,
        taken: Callable[[str], bool] | None = None,
        on_enrol: Callable[[str, list[NDArray[np.float32]]], None] | None = None,
        cpu_time: Callable[[], float] = time.thread_time,
    ) -> None:
        self.embedder = embedder
        self.gallery = gallery
        self.params = params or VoteParams()
        self._taken = taken
        self.on_enrol = on_enrol
        self._lock = threading.Lock()
        self._guesses: deque[IdentityGuess] = deque(maxlen=self.params.window)
        self._embeddings: deque[NDArray[np.float32]] = deque(maxlen=self.params.guest_embeddings)
        self._user: str | None = None
        self._source = ""
        self._present = False
        self._absent_since: float | None = None
        self._unknown_since: float | None = None
        self._next_due = -float("inf")
        """When the vote wants its next look (the rates of ``identify_every_s``/``recheck_every_s``)."""
        self._budget_due = -float("inf")
        """When the CPU budget allows the next look (the last look's start + its cost / budget)."""
        self._cpu_time = cpu_time
        self._reverify = False
        self.settled = False
        """The person is identified and the last look agreed: the next look is a recheck."""
        self.cpu_s = 0.0
        """CPU seconds of all looks so far (embedder and lookup, measured in the looking thread)."""
        self.last_cpu_s = 0.0
        """CPU seconds of the last look."""
        self.identified = 0
        """Faces embedded and looked up so far."""
        self.unusable = 0
        """Face boxes that gave no embedding."""
        self.guests = 0
        """Guests created."""
        self.last = IdentityEstimate()

    # -- frames ------------------------------------------------------------------------------
    @property
    def next_due(self) -> float:
        """When the next face will be identified: the vote's rate, never before the CPU budget allows."""
        return max(self._next_due, self._budget_due)

    def wants_frame(self, now: float) -> bool:
        """Whether a face seen at ``now`` would be identified (the rate limit and the budget)."""
        return now >= self.next_due

    def observe(self, image_bgr: NDArray[np.uint8], boxes: Sequence[Box], now: float) -> IdentityGuess | None:
        """Identify the largest face of a frame taken at ``now`` (when one is due) and vote."""
        if not boxes or now < self.next_due:
            return None
        cpu0 = self._cpu_time()
        embedding = self.embedder.embed(image_bgr, largest(boxes))
        with self._lock:
            guess = self.gallery.nearest(embedding) if embedding is not None else None
            cost = max(0.0, self._cpu_time() - cpu0)
            self.cpu_s += cost
            self.last_cpu_s = cost
            self._budget_due = now + cost / self.params.cpu_budget
            if embedding is None or guess is None:
                self.unusable += 1
                self._next_due = now + self.params.identify_every_s
                return None
            self.identified += 1
            self._present = True
            self._absent_since = None
            self._guesses.append(guess)
            if guess.name is None and self._source in ("guest", "tablet") and self._user is not None:
                self._learn_face(self._user, embedding)  # a guest (or a confirmed user) seen again
            elif guess.name is None:
                self._embeddings.append(embedding)
                if self._unknown_since is None:
                    self._unknown_since = now
            self._decide(now)
            # Settled: identified, and this face agrees (a face that disagrees, or the first face
            # after nobody was in front, is looked at again soon).
            if guess.name is not None and guess.name == self._user:
                self._reverify = False
            self.settled = (
                self._user is not None and not self._reverify and (guess.name == self._user or self._source == "tablet")
            )
            self._next_due = now + (self.params.recheck_every_s if self.settled else self.params.identify_every_s)
            return guess

    def _tally(self) -> tuple[str | None, int, int]:
        """The window's leading answer (a name, or None for unknown), its count and the runner-up's."""
        counts: dict[str | None, int] = {}
        for g in self._guesses:
            counts[g.name] = counts.get(g.name, 0) + 1
        ranked = sorted(counts.items(), key=lambda kv: -kv[1])
        if not ranked:
            return None, 0, 0
        return ranked[0][0], ranked[0][1], ranked[1][1] if len(ranked) > 1 else 0

    def _decide(self, now: float) -> None:
        p = self.params
        leader, count, runner_up = self._tally()
        if count < p.min_votes or count == runner_up or self._source == "tablet":
            return
        if leader is not None:
            if leader != self._user:
                self._user, self._source = leader, "camera"
            self._unknown_since = None
            self._embeddings.clear()  # an enrolled person's odd frames are no guest's face
            return
        # The window says unknown: the person is nobody enrolled (or no longer the one we had:
        # the last min_votes faces were all someone the gallery does not know).
        recent = list(self._guesses)[-p.min_votes :]
        if self._user is not None and any(g.name == self._user for g in recent):
            return  # the carried person still shows up among the last looks
        if self._source != "":
            self._user, self._source = None, ""
        since = self._unknown_since if self._unknown_since is not None else now
        if now - since >= p.guest_after_s:
            self._make_guest()

    def _learn_face(self, name: str, embedding: NDArray[np.float32]) -> None:
        """Add a face the camera did not know to ``name``'s (in the gallery, up to
        ``guest_embeddings`` of them): a guest made before their face was seen is known next time."""
        if self.gallery.count(name) < self.params.guest_embeddings:
            self.gallery.add(name, embedding)
            if self.on_enrol is not None:
                self.on_enrol(name, [embedding])

    def _make_guest(self) -> None:
        taken = self._taken

        def used(name: str) -> bool:
            return name in self.gallery or (taken is not None and taken(name))

        name = guest_name(used)
        self._enrol(name)
        self._user, self._source = name, "guest"
        self._guesses.clear()
        self.guests += 1

    def _enrol(self, name: str) -> None:
        embeddings = list(self._embeddings)
        for e in embeddings:
            self.gallery.add(name, e)
        self._embeddings.clear()
        if embeddings and self.on_enrol is not None:
            self.on_enrol(name, embeddings)

    # -- the loop ----------------------------------------------------------------------------
    def read_identity(self, now: float, position: UserPosition) -> IdentityEstimate:
        """Carry or end the person with the tracked ``position`` at ``now``; the estimate."""
        with self._lock:
            if position is UserPosition.ABSENT:
                if self._absent_since is None:
                    self._absent_since = now
                    self._reverify = True  # whoever comes next is looked at at once (budget allowing)
                    self.settled = False
                    self._next_due = min(self._next_due, now)
                if now - self._absent_since >= self.params.forget_after_s:
                    self._forget()
            else:
                self._absent_since = None
                self._present = True
                if self._guesses:
                    self._decide(now)  # an unknown face that stays becomes a guest, seen or not
            self.last = self._estimate()
            return self.last

    def _forget(self) -> None:
        self._present = False
        self._user, self._source = None, ""
        self._guesses.clear()
        self._embeddings.clear()
        self._unknown_since = None
        self.settled = False
        self._next_due = -float("inf")  # the next face at once (the CPU budget still holds)

    def _estimate(self) -> IdentityEstimate:
        last = self._guesses[-1] if self._guesses else None
        nearest = last.nearest if last is not None else None
        distance = None if last is None or last.distance is None else round(float(last.distance), 4)
        user = self._user
        votes = sum(1 for g in self._guesses if user is not None and g.name == user)
        if not self._present:
            state = "nobody"
        elif user is not None:
            state = "identified"
        else:
            leader, count, runner_up = self._tally()
            unknown = leader is None and count >= self.params.min_votes and count > runner_up
            state = "unknown" if unknown else "identifying"
        return IdentityEstimate(user, self._source, state, nearest, distance, votes, len(self._guesses))

    def confirm(self, user: str, now: float) -> None:
        """The person in front is ``user`` (the tablet's answer): it wins until the track ends;
        the unknown embeddings seen of this person are enrolled under ``user``."""
        with self._lock:
            self._present = True
            self._absent_since = None
            self._enrol(user)
            self._user, self._source = user, "tablet"
            self.settled = True
            self._next_due = now + self.params.recheck_every_s

    def new_guest(self, now: float) -> str:
        """The person says they are none of the enrolled users (the tablet): a guest at once
        (the guest they already are, when the vote made them one meanwhile)."""
        with self._lock:
            self._present = True
            if self._user is None or not self._user.startswith(GUEST_PREFIX):
                self._make_guest()
            self._source = "tablet"
            return str(self._user)

    def enrolled(self) -> list[str]:
        return [n for n in self.gallery.names() if not n.startswith(GUEST_PREFIX)]

    def health(self) -> DeviceHealth:
        n = len(self.gallery)
        looks = self.identified + self.unusable
        cost = f" ({1000 * self.cpu_s / looks:.0f} ms of CPU a look)" if looks else ""
        return DeviceHealth(True, f"{self.embedder.name}, {n} user{'s' if n != 1 else ''} enrolled; "
                                  f"{self.identified} faces identified, {self.unusable} unusable{cost}, "
                                  f"{self.guests} new guests")  # fmt: skip
