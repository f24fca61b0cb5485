"""The decision loop: HAL in, behaviours out, one tick at a time (Figure 1 of the paper).

Each tick the loop

1. reads the HAL: touch and voice-activity events, and the user's position from a
   :class:`~dms.user_position.UserPositionSource` (the camera detector on the robot, the oracle of
   the simulated world in simulations);
2. integrates the drives over the time since the last tick, with the running behaviour's effect
   (Sleep lowers Rest);
3. ticks the running behaviour; when it ends, applies its completion effect (a finished game
   satiates Interaction), computes the reward (the change of wellbeing since the action was
   chosen) and updates the Q-table of the current user;
4. computes the motivations and the dominant one, and when the robot is free and a motivation is
   dominant, chooses the next action with Boltzmann selection and starts its behaviour;
5. returns a :class:`Tick` record (what the trace writes).

Nothing waits: :meth:`DmsLoop.tick` does one step and returns, :meth:`DmsLoop.run` paces ticks
with the injected clock. The same object runs on the fakes or on real drivers from a config. A
device error never stops the loop: reads that fail count as no event, a behaviour whose device
fails is ended (``aborted``) and the next decision is taken as usual.
"""

from __future__ import annotations

import logging
import random
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from dms.behaviours import AttractAttention, Behaviour, Context, PlayGame, Sleep, Status
from dms.learning import IDLE, NO_MOTIVATION, Learner
from dms.model import Drive
from dms.params import DmsParams, PhaseParams
from dms.policy import DEFAULT_USER, PolicyBook, UserLearning
from dms.user_position import UserPosition, UserPositionSource
from mini_hw.errors import HalError
from mini_hw.robot import Robot

log = logging.getLogger(__name__)
"""Decisions at DEBUG, absorbed device errors at WARNING."""


class Tick:
    """One loop tick: the values the trace records."""

    __slots__ = ("t", "phase", "drives", "motivations", "dominant", "position", "action", "wellbeing_pct")

    def __init__(
        self,
        t: float,
        phase: str,
        drives: tuple[float, ...],
        motivations: tuple[float, ...],
        dominant: str | None,
        position: UserPosition,
        action: str | None,
        wellbeing_pct: float,
    ) -> None:
        self.t = t
        self.phase = phase
        self.drives = drives
        self.motivations = motivations
        self.dominant = dominant
        self.position = position
        self.action = action
        self.wellbeing_pct = wellbeing_pct

    def __repr__(self) -> str:
        return (
            f"Tick(t={self.t:.1f}, phase={self.phase}, drives={self.drives}, dominant={self.dominant}, "
            f"user={self.position.value}, action={self.action}, wb={self.wellbeing_pct:.1f}%)"
        )


@dataclass(frozen=True)
class Decision:
    """One finished action and what it taught: the Q-learning transition."""

    user_id: str
    t_start: float
    t_end: float
    state: tuple[str, str]
    action: str
    reward: float
    next_state: tuple[str | None, str]
    completed: bool
    reason: str
    phase: str
    q_after: float | None
    """The new Q value (None when the phase does not learn)."""


DecisionHook = Callable[[Decision], None]


class DmsLoop:
    """The decision-making system running on a robot.

    ``policies`` holds the Q-table and phase progress of each user; :attr:`user_id` selects whose
    (set it when the robot recognises someone else). ``advance_schedule``: count the loop's time
    toward the phases of the current user (the paper's experiment); when False the phase is fixed
    with :meth:`set_phase`.
    """

    def __init__(
        self,
        robot: Robot,
        source: UserPositionSource,
        params: DmsParams | None = None,
        *,
        policies: PolicyBook | None = None,
        user_id: str = DEFAULT_USER,
        rng: random.Random | None = None,
        advance_schedule: bool = True,
        on_decision: DecisionHook | None = None,
        external_decisions: bool = False,
    ) -> None:
        self.robot = robot
        self.clock = robot.clock
        self.source = source
        self.params = params if params is not None else DmsParams()
        self.policies = policies if policies is not None else PolicyBook(self.params)
        self.rng = rng if rng is not None else random.Random()
        self.advance_schedule = advance_schedule
        self.on_decision = on_decision
        p = self.params
        self.drives = [Drive(d, self.clock.now()) for d in p.drives]
        self._names = tuple(d.name for d in p.drives)
        self._motivation_names = p.motivations
        self._levels = tuple(d.activation_level for d in p.drives)
        self._stimuli = tuple(d.stimulus for d in p.drives)
        self._when = tuple(d.stimulus_when for d in p.drives)
        self._lowered_by = tuple(d.lowered_by for d in p.drives)
        self._reset_by = tuple(d.reset_by for d in p.drives)
        self._ideal = p.wellbeing_ideal
        self._fixed_phase: PhaseParams | None = None
        self._interrupt_dominant = p.interrupt_on_dominant_change
        self._interrupt_positions = frozenset(p.interrupt_on_positions)
        self.behaviour: Behaviour | None = None
        self.position = UserPosition.ABSENT
        self.dominant: str | None = None
        self._last_t: float | None = None
        self._decision_state: tuple[str, str] | None = None
        self._decision_wb = 0.0
        self._decision_t = 0.0
        self._idle = False
        self._wait_action: str | None = None
        """With ``no_dominant = "wait"``: the action whose transition waits for the next decision."""
        self._wait_info: tuple[bool, str] = (False, "")
        self._learning: UserLearning = self.policies.get(user_id)
        self._learner = Learner(self._learning.table, self.rng)
        self.external_decisions = external_decisions
        """When True the loop does not choose: it sets :attr:`pending` and waits for :meth:`act`
        (how the Gymnasium-style environment hands decisions to another learner)."""
        self.pending: tuple[str, UserPosition] | None = None
        self.faults: deque[HalError] = deque(maxlen=100)
        """The most recent device errors the loop absorbed."""
        self.fault_count = 0

    # -- who and which phase -----------------------------------------------------------------
    @property
    def user_id(self) -> str:
        return self._learning.user_id

    @user_id.setter
    def user_id(self, user_id: str) -> None:
        """Switch to another user's Q-table (the running action is credited to the previous one)."""
        if user_id == self._learning.user_id:
            return
        self._learning = self.policies.get(user_id)
        self._learner = Learner(self._learning.table, self.rng)
        self._decision_state = None  # an action chosen for someone else teaches this user nothing
        self._idle = False
        self._wait_action = None

    @property
    def learning(self) -> UserLearning:
        return self._learning

    @property
    def phase(self) -> PhaseParams:
        return self._fixed_phase if self._fixed_phase is not None else self._learning.schedule.phase

    def set_phase(self, phase: PhaseParams | None) -> None:
        """Fix the learning rate and temperature (None: follow the user's schedule again)."""
        self._fixed_phase = phase

    # -- the loop ----------------------------------------------------------------------------
    def tick(self) -> Tick:
        """One step of the loop at the clock's current time."""
        robot = self.robot
        now = self.clock.now()
        dt = 0.0 if self._last_t is None else now - self._last_t
        self._last_t = now
        touched, speech = self._read_events()
        try:
            position = self.source.read_position(now)
        except HalError as exc:  # perception's device failed: keep the last known position
            self._absorb(exc)
            position = self.position
        previous_position = self.position
        self.position = position
        user_present = position is not UserPosition.ABSENT

        behaviour = self.behaviour
        lowering_action = behaviour.action if (behaviour is not None and behaviour.lowering) else None
        values = []
        for drive, lowered_by in zip(self.drives, self._lowered_by, strict=True):
            values.append(drive.advance(now, dt, lowering_action is not None and lowered_by == lowering_action))
        if self.advance_schedule and self._fixed_phase is None and dt > 0:
            self._learning.schedule.advance(dt)

        if behaviour is not None:
            rested = all(v == 0.0 for v, lb in zip(values, self._lowered_by, strict=True) if lb == behaviour.action)
            ctx = Context(robot, now, position, touched, speech, rested)
            try:
                status = behaviour.tick(ctx)
            except HalError as exc:
                self._absorb(exc)
                behaviour.reason = f"device error: {exc}"
                status = Status.ABORTED
            if status is not Status.RUNNING:
                self._end_behaviour(ctx, values)

        motivations, dominant = self._motivate(values, user_present)
        state = self._decision_state
        if (
            self.behaviour is not None
            and state is not None
            and (
                (self._interrupt_dominant and dominant != state[0])
                # A change into sitting / standing up since the previous tick (not since the
                # decision: a second "standing up" during the same action is a change too).
                or (position is not previous_position and position.value in self._interrupt_positions)
            )
        ):
            self.behaviour.reason = "the state changed"
            self._end_behaviour(Context(robot, now, position, touched, speech), values)
            motivations, dominant = self._motivate(values, user_present)
        self.dominant = dominant

        if self.behaviour is None:
            if dominant is not None:
                if self._idle:
                    self._end_idle(now, dominant, position, values)
                if self.external_decisions:
                    self.pending = (dominant, position)
                else:
                    self._decide(now, dominant, position, touched, speech, values)
            elif self.pending is not None:
                self.pending = None
            elif not self._idle and self._learning.table.learns_idle:
                self._idle = True
                self._decision_state = (NO_MOTIVATION, position.value)
                self._decision_wb = self._ideal - sum(values)
                self._decision_t = now

        behaviour = self.behaviour
        return Tick(
            now,
            self.phase.name,
            tuple(d.value for d in self.drives),
            motivations,
            dominant,
            position,
            behaviour.action if behaviour is not None else None,
            100.0 * (self._ideal - sum(d.value for d in self.drives)) / self._ideal,
        )

    def sync(self) -> None:
        """Account the time since the last tick (drives and schedule) without deciding anything:
        call it when stopping, so the last tick's period counts."""
        now = self.clock.now()
        if self._last_t is None or now <= self._last_t:
            return
        dt = now - self._last_t
        self._last_t = now
        behaviour = self.behaviour
        lowering_action = behaviour.action if (behaviour is not None and behaviour.lowering) else None
        for drive, lowered_by in zip(self.drives, self._lowered_by, strict=True):
            drive.advance(now, dt, lowering_action is not None and lowered_by == lowering_action)
        if self.advance_schedule and self._fixed_phase is None:
            self._learning.schedule.advance(dt)

    def run(self, duration_s: float, on_tick: Callable[[Tick], None] | None = None) -> None:
        """Tick every ``tick_s`` for ``duration_s`` of clock time (wall time on the robot)."""
        until = self.clock.now() + duration_s
        period = self.params.tick_s
        next_t = self.clock.now()
        while self.clock.now() < until:
            record = self.tick()
            if on_tick is not None:
                on_tick(record)
            next_t += period
            self.clock.sleep(max(0.0, next_t - self.clock.now()))

    def stop(self) -> None:
        """Stop the running behaviour (it teaches nothing) and leave the robot in its neutral look."""
        self._idle = False
        self._wait_action = None
        self._decision_state = None
        behaviour = self.behaviour
        if behaviour is None:
            return
        self.behaviour = None
        try:
            behaviour.stop(Context(self.robot, self.clock.now(), self.position))
        except HalError as exc:
            self._absorb(exc)

    # -- internals ---------------------------------------------------------------------------
    def _motivate(self, values: list[float], user_present: bool) -> tuple[tuple[float, ...], str | None]:
        motivations = []
        best = -1
        best_m = 0.0
        for i, value in enumerate(values):
            if value < self._levels[i]:
                motivations.append(0.0)
                continue
            when = self._when[i]
            if (when == "user_present" and user_present) or (when == "user_absent" and not user_present):
                m = value + self._stimuli[i]
            else:
                m = value
            motivations.append(m)
            if best < 0 or m > best_m:
                best, best_m = i, m
        return tuple(motivations), (self._motivation_names[best] if best >= 0 else None)

    def _read_events(self) -> tuple[bool, bool]:
        touched = speech = False
        robot = self.robot
        try:
            for event in robot.touch.poll_events():
                touched = touched or event.touched
        except HalError as exc:
            self._absorb(exc)
        try:
            for voice_event in robot.voice.poll_events():
                speech = speech or voice_event.kind.value == "speech_started"
        except HalError as exc:
            self._absorb(exc)
        return touched, speech

    def _absorb(self, exc: HalError) -> None:
        self.fault_count += 1
        self.faults.append(exc)
        log.warning("device error absorbed by the decision loop: %s", exc)

    def _make(self, action: str) -> Behaviour:
        b = self.params.behaviours
        if action == "play_game":
            return PlayGame(b.play_game, self.rng)
        if action == "attract_attention":
            return AttractAttention(b.attract_attention, self.rng)
        if action == "sleep":
            return Sleep(b.sleep)
        raise ValueError(f"unknown action {action!r}")

    def act(self, action: str) -> None:
        """Start ``action`` for the pending decision (with ``external_decisions``)."""
        if self.pending is None:
            raise RuntimeError("no decision is pending (tick until loop.pending is set)")
        dominant, position = self.pending
        allowed = self._learning.table.allowed(dominant, position.value)
        if action not in allowed:
            raise ValueError(
                f"{action!r} is not allowed when the user is {position.value} (allowed: {', '.join(allowed)})"
            )
        self.pending = None
        values = [d.value for d in self.drives]
        self._decide(self.clock.now(), dominant, position, False, False, values, action)

    def _decide(
        self,
        now: float,
        dominant: str,
        position: UserPosition,
        touched: bool,
        speech: bool,
        values: list[float],
        action: str | None = None,
    ) -> None:
        if action is None:
            action = self._learner.choose(dominant, position.value, self.phase.temperature)
        behaviour = self._make(action)
        ctx = Context(self.robot, now, position, touched, speech)
        self.behaviour = behaviour
        self._decision_state = (dominant, position.value)
        self._decision_wb = self._ideal - sum(values)
        self._decision_t = now
        try:
            behaviour.start(ctx)
        except HalError as exc:
            self._absorb(exc)
            behaviour.reason = f"device error at start: {exc}"
            self._end_behaviour(ctx, values)

    def _end_idle(self, now: float, dominant: str, position: UserPosition, values: list[float]) -> None:
        """A motivation became dominant after a time without one: learn the value of idling."""
        state = self._decision_state
        action = self._wait_action if self._wait_action is not None else IDLE
        completed, reason = self._wait_info if self._wait_action is not None else (True, "")
        self._idle = False
        self._wait_action = None
        self._decision_state = None
        if state is None:
            return
        reward = (self._ideal - sum(values)) - self._decision_wb
        phase = self.phase
        q_after: float | None = None
        if action != IDLE:
            self._learning.decisions += 1
        if phase.alpha > 0:
            q_after = self._learning.table.update(state, action, reward, (dominant, position.value), phase.alpha)
        if self.on_decision is not None:
            why = "a motivation became dominant"
            if action != IDLE:
                why = f"{reason}; then waited for a dominant motivation"
            self.on_decision(
                Decision(
                    self._learning.user_id, self._decision_t, now, state, action, reward,
                    (dominant, position.value), completed, why, phase.name, q_after,
                )
            )  # fmt: skip

    def _end_behaviour(self, ctx: Context, values: list[float]) -> None:
        behaviour = self.behaviour
        assert behaviour is not None
        self.behaviour = None
        try:
            behaviour.stop(ctx)
        except HalError as exc:
            self._absorb(exc)
        if behaviour.completed:
            for i, reset_by in enumerate(self._reset_by):
                if reset_by == behaviour.action:
                    self.drives[i].satiate(ctx.now)
                    values[i] = 0.0
        state = self._decision_state
        self._decision_state = None
        if state is None:
            return
        reward = (self._ideal - sum(values)) - self._decision_wb
        _, next_dominant = self._motivate(values, ctx.position is not UserPosition.ABSENT)
        if next_dominant is None and self._learning.table.learning.no_dominant == "wait":
            # No state to bootstrap from: learn it at the next decision (see _end_idle).
            self._decision_state = state
            self._idle = True
            self._wait_action = behaviour.action
            self._wait_info = (behaviour.completed, behaviour.reason)
            return
        next_state = (next_dominant, ctx.position.value)
        phase = self.phase
        q_after: float | None = None
        learning = self._learning
        learning.decisions += 1
        if phase.alpha > 0:
            q_after = learning.table.update(state, behaviour.action, reward, next_state, phase.alpha)
        if log.isEnabledFor(logging.DEBUG):
            log.debug(
                "t=%.1f user=%s %s in (%s, %s) ended (%s): reward %.2f, next (%s, %s), Q=%s",
                ctx.now, learning.user_id, behaviour.action, state[0], state[1], behaviour.reason or "done",
                reward, next_state[0] or "none", next_state[1], "-" if q_after is None else f"{q_after:.2f}",
            )  # fmt: skip
        if self.on_decision is not None:
            self.on_decision(
                Decision(
                    learning.user_id,
                    self._decision_t,
                    ctx.now,
                    state,
                    behaviour.action,
                    reward,
                    next_state,
                    behaviour.completed,
                    behaviour.reason,
                    phase.name,
                    q_after,
                )
            )
