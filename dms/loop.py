"""The decision loop: HAL in, behaviours out, one tick at a time (Figure 1 of the paper).

Each :meth:`DmsLoop.tick` follows the figure:

1. **read the user**: touch and voice-activity events from the HAL, and the user's position from a
   :class:`~dms.user_position.UserPositionSource` (the camera detector on the robot, the oracle of
   the simulated world in simulations);
2. **update the drives** over the time since the last tick, with the running behaviour's effect
   (Sleep lowers Rest);
3. **run the behaviour** chosen at the last decision; when it ends, apply its completion effect (a
   finished game satiates Interaction) and **learn from that decision**: the reward is the change
   of wellbeing since it was taken, and the current user's learner (:mod:`dms.learners`) updates
   their Q-table;
4. compute the **motivations and the dominant one** (a change into sitting / standing up also
   ends the running behaviour: a decision point);
5. when the robot is free and a motivation is dominant, **decide** the next action (the
   :class:`~dms.decisions.Decider`: Boltzmann selection on the Q-table) and start its behaviour;
6. return a :class:`Tick` record (what the trace writes).

The research variants live in small strategy objects (:mod:`dms.decisions`): who decides
(Boltzmann, or an outside learner through :attr:`DmsLoop.pending` / :meth:`DmsLoop.act`), and what
time without a dominant motivation teaches (``[dms.learning] no_dominant``). The actions come from
the behaviour registry (:mod:`dms.behaviours`).

Nothing waits: :meth:`DmsLoop.tick` does one step and returns; the one tick driver,
:class:`dms.runtime.Runtime`, paces the ticks on the injected clock (and gives the camera detector
its time between them). The same object runs on the fakes or on real drivers from a config. A
device error never stops the loop: reads that fail count as no event, a behaviour whose device
fails (at its start or while it runs) is ended (``aborted``) and is **not a learning step** (no Q
update, no visit, no decision counted: it tells nothing about the user), and its action is left
out of the next choices for a back-off (:mod:`dms.unavailable`), so the robot does what it can
still do, or waits, instead of deciding again at every tick. Only an action's essential outputs
count: one that only decorates it (the LEDs) is skipped when its device fails, the behaviour
runs and is learned (:meth:`dms.behaviours.base.Behaviour.decorate`, ``docs/dms.md``).
"""

from __future__ import annotations

import logging
import random
from collections import deque
from typing import TYPE_CHECKING

from dms.behaviours import Behaviour, Context, Status
from dms.decisions import (
    NO_DOMINANT_STRATEGIES,
    BoltzmannDecider,
    Decider,
    Decision,
    DecisionHook,
    ExternalDecider,
    OpenDecision,
)
from dms.learning import IDLE, NO_MOTIVATION, Learner
from dms.model import Homeostasis
from dms.params import DmsParams, PhaseParams
from dms.policy import DEFAULT_USER, PolicyBook, UserLearning
from dms.records import Tick, UserInput, read_user
from dms.telemetry.topics import DMS_Q_UPDATE, DMS_STATE, q_update_message, state_message
from dms.unavailable import FailingOutputs, UnavailableActions
from dms.user_position import UserPosition, UserPositionSource
from mini_hw.errors import HalError
from mini_hw.robot import Robot

if TYPE_CHECKING:
    from dms.user_switch import UserSwitch

__all__ = ["Decision", "DecisionHook", "DmsLoop", "Tick"]

log = logging.getLogger(__name__)
"""Decisions at DEBUG, absorbed device errors at WARNING."""


class DmsLoop:
    """The decision-making system running on a robot.

    ``policies`` holds the Q-table and phase progress of each user; :attr:`user_id` selects whose
    (set it when the robot recognises someone else). ``advance_schedule``: count the loop's time
    toward the phases of the current user (the paper's experiment); when False the phase is fixed
    with :meth:`set_phase`. ``decider`` chooses the actions (default: Boltzmann selection on the
    Q-table); ``external_decisions=True`` is the :class:`~dms.decisions.ExternalDecider`.
    ``who`` switches the user when the robot identifies someone else (:mod:`dms.user_switch`).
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
        decider: Decider | None = None,
        who: UserSwitch | None = None,
    ) -> None:
        self.robot = robot
        self.who = who
        """Identification (:mod:`dms.user_switch`): who is in front, read each tick; the user
        switched to at a decision boundary. None: :attr:`user_id` stays as set."""
        self.clock = robot.clock
        self.source = source
        self.params = params if params is not None else DmsParams()
        self.policies = policies if policies is not None else PolicyBook(self.params)
        self.rng = rng if rng is not None else random.Random()
        self.advance_schedule = advance_schedule
        self.on_decision = on_decision
        p = self.params
        self.created_at = self.clock.now()
        """When the drives started (a replay builds its loop at this recorded time)."""
        self.homeostasis = Homeostasis(p, self.created_at)
        """The drives, motivations and wellbeing (:mod:`dms.model`)."""
        self.drives = self.homeostasis.drives
        self._fixed_phase: PhaseParams | None = None
        self._interrupt_dominant = p.interrupt_on_dominant_change
        self._interrupt_positions = frozenset(p.interrupt_on_positions)
        self.behaviour: Behaviour | None = None
        self.position = UserPosition.ABSENT
        self.dominant: str | None = None
        self._last_t: float | None = None
        self._open: OpenDecision | None = None
        """The decision whose behaviour runs (None: it teaches nothing)."""
        self._no_dominant = NO_DOMINANT_STRATEGIES[p.learning.no_dominant]()
        self._learning: UserLearning = self.policies.get(user_id)
        self._learner = Learner(self._learning.table, self.rng)
        self.external_decisions = external_decisions or isinstance(decider, ExternalDecider)
        """When True the loop does not choose: it sets :attr:`pending` and waits for :meth:`act`
        (how the Gymnasium-style environment hands decisions to another learner)."""
        self.decider: Decider = decider or (ExternalDecider() if external_decisions else BoltzmannDecider())
        self.pending: tuple[str, UserPosition] | None = None
        self.faults: deque[HalError] = deque(maxlen=100)
        """The most recent device errors the loop absorbed."""
        self.fault_count = 0
        self.unavailable = UnavailableActions()
        """Actions whose behaviour could not run lately, left out of the choice for a while."""
        self.outputs = FailingOutputs()
        """Devices whose decorative outputs fail now (every behaviour notes them here: said once)."""
        self._behaviour_error: HalError | None = None
        """The device error that ended the running behaviour (its decision is then not learned)."""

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
        self._open = None  # an action chosen for someone else teaches this user nothing
        self._behaviour_error = None
        self._no_dominant.reset()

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
        """One step of the loop at the clock's current time (Figure 1; the module docstring)."""
        now = self.clock.now()
        dt = 0.0 if self._last_t is None else now - self._last_t
        self._last_t = now
        user = self._read_user(now)
        if self.who is not None:
            self.who.read(now, user.position)
        values = self._update_drives(now, dt)
        self._run_behaviour(now, user, values)
        motivations, dominant = self.homeostasis.motivate(values, user.present)
        if self._state_changed(dominant, user):
            assert self.behaviour is not None
            self.behaviour.reason = "the state changed"
            self._end_behaviour(user.context(self.robot, now), values)
            motivations, dominant = self.homeostasis.motivate(values, user.present)
        self.dominant = dominant
        if self.behaviour is None and self._whose_decision(now, user):
            self._when_free(now, dominant, user, values)
        return self._record(now, motivations, dominant)

    def sync(self) -> None:
        """Account the time since the last tick (drives and schedule) without deciding anything:
        call it when stopping, so the last tick's period counts."""
        now = self.clock.now()
        if self._last_t is None or now <= self._last_t:
            return
        dt = now - self._last_t
        self._last_t = now
        self._update_drives(now, dt)

    def stop(self) -> None:
        """Stop the running behaviour (it teaches nothing) and leave the robot in its neutral look."""
        self._no_dominant.reset()
        self._open = None
        self._behaviour_error = None
        behaviour = self.behaviour
        if behaviour is None:
            return
        self.behaviour = None
        try:
            behaviour.stop(Context(self.robot, self.clock.now(), self.position))
        except HalError as exc:
            self._absorb(exc)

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
        self._start(
            self.clock.now(),
            dominant,
            UserInput(False, False, position, False, position is not UserPosition.ABSENT),
            values,
            action,
        )

    # -- the steps of a tick -----------------------------------------------------------------
    def _read_user(self, now: float) -> UserInput:
        user = read_user(self.robot, self.source, now, self.position, self._absorb)
        self.position = user.position
        return user

    def _update_drives(self, now: float, dt: float) -> list[float]:
        behaviour = self.behaviour
        lowering = behaviour.action if (behaviour is not None and behaviour.lowering) else None
        values = self.homeostasis.advance(now, dt, lowering)
        if self.advance_schedule and self._fixed_phase is None and dt > 0:
            self._learning.schedule.advance(dt)
        return values

    def _run_behaviour(self, now: float, user: UserInput, values: list[float]) -> None:
        behaviour = self.behaviour
        if behaviour is None:
            return
        ctx = user.context(self.robot, now, self.homeostasis.rested(behaviour.action, values))
        try:
            status = behaviour.tick(ctx)
        except HalError as exc:
            self._absorb(exc)
            self._behaviour_error = exc
            behaviour.reason = f"device error: {exc}"
            status = Status.ABORTED
        if status is not Status.RUNNING:
            self._end_behaviour(ctx, values)

    def _state_changed(self, dominant: str | None, user: UserInput) -> bool:
        """Whether the running behaviour ends because the state changed (a decision point)."""
        opened = self._open
        if self.behaviour is None or opened is None:
            return False
        # A change into sitting / standing up since the previous tick (not since the decision: a
        # second "standing up" during the same action is a change too).
        return (self._interrupt_dominant and dominant != opened.state[0]) or (
            user.moved and user.position.value in self._interrupt_positions
        )

    def _whose_decision(self, now: float, user: UserInput) -> bool:
        """At a decision boundary: switch to the user in front (identification on); False while
        the tablet asks who is there (no decision then)."""
        who = self.who
        if who is None:
            return True
        user_id, wait = who.at_boundary(self.robot, user.position, now, self.user_id)
        self.user_id = user_id
        return not wait

    def _when_free(self, now: float, dominant: str | None, user: UserInput, values: list[float]) -> None:
        if dominant is not None:
            state = (dominant, user.position.value)
            excluded = self.unavailable.excluded(now)
            if excluded and excluded.issuperset(self._learning.table.allowed(*state)):
                return  # nothing allowed here can run now: wait (no decision) until one may again
            settled = self._no_dominant.settle()
            if settled is not None:
                self._learn(settled.opened, now, values, state, settled.completed, settled.reason)
            self._learner.exclude = excluded
            action = self.decider.choose(state, self._learner, self.phase.temperature)
            if action is None:
                self.pending = (dominant, user.position)
            else:
                self._start(now, dominant, user, values, action)
        elif self.pending is not None:
            self.pending = None  # the pending decision's motivation is gone
        else:
            self._no_dominant.free(now, user.position, self.homeostasis.wellbeing(values))

    def _record(self, now: float, motivations: tuple[float, ...], dominant: str | None) -> Tick:
        behaviour = self.behaviour
        drives = tuple(d.value for d in self.drives)
        record = Tick(
            now,
            self.phase.name,
            drives,
            motivations,
            dominant,
            self.position,
            behaviour.action if behaviour is not None else None,
            self.homeostasis.wellbeing_pct(drives),
        )
        if self.who is not None:
            self.who.publish(now, self.user_id)
        if DMS_STATE.subscribed:  # the one place a tick leaves the loop for the telemetry
            body = self.homeostasis
            DMS_STATE.publish(now, state_message(record, body.drive_names, body.motivation_names, self.user_id))
        return record

    # -- internals ---------------------------------------------------------------------------
    def _absorb(self, exc: HalError) -> None:
        self.fault_count += 1
        self.faults.append(exc)
        log.warning("device error absorbed by the decision loop: %s", exc)

    def _start(self, now: float, dominant: str, user: UserInput, values: list[float], action: str) -> None:
        behaviours = self.params.behaviours
        behaviour = behaviours.spec(action).make(behaviours[action], self.rng)
        behaviour.outputs = self.outputs
        ctx = user.context(self.robot, now)
        self.behaviour = behaviour
        self._open = OpenDecision((dominant, user.position.value), action, now, self.homeostasis.wellbeing(values))
        try:
            behaviour.start(ctx)
        except HalError as exc:
            self._absorb(exc)
            self._behaviour_error = exc
            behaviour.reason = f"device error at start: {exc}"
            self._end_behaviour(ctx, values)

    def _end_behaviour(self, ctx: Context, values: list[float]) -> None:
        behaviour = self.behaviour
        assert behaviour is not None
        self.behaviour = None
        try:
            behaviour.stop(ctx)
        except HalError as exc:
            self._absorb(exc)
        if behaviour.completed:
            self.homeostasis.satiate(behaviour.action, ctx.now, values)
        opened = self._open
        self._open = None
        error, self._behaviour_error = self._behaviour_error, None
        if error is not None:  # it could not run: not a learning step, and not chosen again for a while
            backoff = self.unavailable.failed(behaviour.action, ctx.now)
            log.warning("%s could not run (%s): not learned, left out of the choice for %g s",
                        behaviour.action, error, backoff)  # fmt: skip
            return
        self.unavailable.ran(behaviour.action)
        if opened is None:
            return
        _, next_dominant = self.homeostasis.motivate(values, ctx.position is not UserPosition.ABSENT)
        if next_dominant is None and self._no_dominant.defer(opened, behaviour.completed, behaviour.reason):
            return  # no state to bootstrap from: learned at the next decision
        next_state = (next_dominant, ctx.position.value)
        self._learn(opened, ctx.now, values, next_state, behaviour.completed, behaviour.reason)

    def _learn(
        self,
        opened: OpenDecision,
        now: float,
        values: list[float],
        next_state: tuple[str | None, str],
        completed: bool,
        reason: str,
    ) -> None:
        """Learn the transition of ``opened`` toward ``next_state`` (reward: the wellbeing change)."""
        reward = self.homeostasis.wellbeing(values) - opened.wellbeing
        learning = self._learning
        phase = self.phase
        if opened.action != IDLE:
            learning.decisions += 1
        # The user's learner (``[dms.learning] algorithm``) learns it; any draw it makes (Dyna-Q+'s
        # planning) comes from the loop's seeded generator, so a replay repeats it.
        q_after = learning.user_learner.learn(learning.table, opened.state, opened.action, reward,
                                              (next_state[0] or NO_MOTIVATION, next_state[1]), phase.alpha,
                                              self.rng)  # fmt: skip
        if log.isEnabledFor(logging.DEBUG):
            log.debug(
                "t=%.1f user=%s %s in (%s, %s) ended (%s): reward %.2f, next (%s, %s), Q=%s",
                now, learning.user_id, opened.action, opened.state[0], opened.state[1], reason or "done",
                reward, next_state[0] or "none", next_state[1], "-" if q_after is None else f"{q_after:.2f}",
            )  # fmt: skip
        if self.on_decision is not None or DMS_Q_UPDATE.subscribed:
            decision = Decision(
                learning.user_id, opened.t, now, opened.state, opened.action, reward, next_state,
                completed, reason, phase.name, q_after,
            )  # fmt: skip
            if DMS_Q_UPDATE.subscribed:  # the one place a Q update leaves the loop for the telemetry
                DMS_Q_UPDATE.publish(now, q_update_message(decision))
            if self.on_decision is not None:
                self.on_decision(decision)
