"""The three actions of the paper (section 6.2) as behaviours that really drive the HAL.

A behaviour is started, then ticked once per loop tick until it reports that it is over; it never
waits on the clock, so the loop stays in charge and can stop it at any tick (:meth:`stop`). Each
behaviour only uses the device interfaces of :class:`mini_hw.robot.Robot`, so the same code runs on
the fakes and on the real robot.

- :class:`PlayGame`: a random game of the repertoire, question by question on the tablet, waiting
  for the user's answers; it is *completed* (and satiates Interaction) only when every question was
  answered. It ends unfinished when the user leaves or stops answering.
- :class:`AttractAttention`: one of the paper's utterances through the speaker, an arm wave and a
  head turn, then a short wait for a reaction.
- :class:`Sleep`: eyes closed, LEDs dimmed, snoring, for up to 60 s; touch (optionally voice)
  wakes it. While it runs, the drives it lowers fall (Rest: -2.4 points / 5 s).
"""

from __future__ import annotations

import abc
import enum
import random
from dataclasses import dataclass, field

from dms.games import Game, Question, builtin_games
from dms.params import AttractParams, PlayGameParams, SleepParams
from dms.user_position import UserPosition
from mini_hw.devices.eyes import Expression
from mini_hw.devices.leds import RGB
from mini_hw.devices.tablet import TabletEventKind
from mini_hw.robot import Robot


class Status(enum.Enum):
    RUNNING = "running"
    DONE = "done"
    """Ran to its natural end."""
    ABORTED = "aborted"
    """Ended early: the user left, nobody answered, the robot was woken, or the loop stopped it."""


@dataclass
class Context:
    """What a behaviour may look at during one tick."""

    robot: Robot
    now: float
    position: UserPosition
    touched: bool = False
    """A touch began since the previous tick."""
    speech: bool = False
    """Speech started since the previous tick."""
    rested: bool = False
    """Every drive this behaviour lowers is at 0."""


class Behaviour(abc.ABC):
    """One running action. Subclasses set ``action`` (the name used in the Q-table and trace)."""

    action: str = ""

    def __init__(self) -> None:
        self.started_at = 0.0
        self.completed = False
        """Whether the action achieved its effect (for Play game: a whole game was played)."""
        self.lowering = False
        """Whether the drives this action lowers are falling now (Sleep: while asleep)."""
        self.reason = ""
        """Why it ended (for logs)."""

    def start(self, ctx: Context) -> None:
        self.started_at = ctx.now
        self._start(ctx)

    def tick(self, ctx: Context) -> Status:
        return self._tick(ctx)

    def stop(self, ctx: Context) -> None:
        """Put the robot back in its neutral look; called once, whether it finished or not."""
        self.lowering = False
        self._stop(ctx)

    @abc.abstractmethod
    def _start(self, ctx: Context) -> None: ...

    @abc.abstractmethod
    def _tick(self, ctx: Context) -> Status: ...

    def _stop(self, ctx: Context) -> None:
        return None

    def elapsed(self, ctx: Context) -> float:
        return ctx.now - self.started_at

    def __repr__(self) -> str:
        return f"<{type(self).__name__} since {self.started_at:.1f}>"


@dataclass
class GameRecord:
    """What happened in one game, for logs and tests."""

    game: str
    answers: list[tuple[float, int, bool]] = field(default_factory=list)


class PlayGame(Behaviour):
    action = "play_game"

    def __init__(self, params: PlayGameParams, rng: random.Random, games: tuple[Game, ...] | None = None) -> None:
        super().__init__()
        self.params = params
        self.rng = rng
        self.games = games if games is not None else builtin_games()
        self.record: GameRecord | None = None
        self._questions: list[Question] = []
        self._index = 0
        self._content_id = 0
        self._asked_at = 0.0

    def _start(self, ctx: Context) -> None:
        game = self.rng.choice(self.games)
        self.record = GameRecord(game.name)
        self._questions = game.pick(self.params.questions, self.rng)
        self._index = 0
        ctx.robot.speaker.say(f"Let's play {game.name}!")
        ctx.robot.leds.set_cheeks(RGB(255, 120, 160))
        ctx.robot.eyes.show(Expression.HAPPY)
        self._ask(ctx)

    def _ask(self, ctx: Context) -> None:
        q = self._questions[self._index]
        self._content_id = ctx.robot.tablet.show_question(q.text, q.options, q.correct)
        self._asked_at = ctx.now

    def _tick(self, ctx: Context) -> Status:
        robot = ctx.robot
        for event in robot.tablet.poll_events():
            if event.kind is not TabletEventKind.CHOICE or event.content_id != self._content_id:
                continue  # a touch, or a late answer to an earlier screen
            q = self._questions[self._index]
            right = event.choice == q.correct
            assert self.record is not None
            self.record.answers.append((event.timestamp, int(event.choice or 0), right))
            if self.params.feedback:
                robot.speaker.say("Well done!" if right else "Oh, not quite.")
            self._index += 1
            if self._index >= len(self._questions):
                self.completed = True
                self.reason = "game over"
                robot.tablet.show_text("Thanks for playing with me!")
                return Status.DONE
            self._ask(ctx)
            return Status.RUNNING
        if ctx.position in (UserPosition.FAR, UserPosition.ABSENT):
            self.reason = "the user left"
            return Status.ABORTED
        if ctx.now - self._asked_at >= self.params.answer_timeout_s:
            self.reason = "no answer"
            return Status.ABORTED
        return Status.RUNNING

    def _stop(self, ctx: Context) -> None:
        robot = ctx.robot
        if not self.completed:
            robot.tablet.clear()
        robot.leds.set_cheeks(RGB(0, 0, 0))
        # The eyes stay happy after a game (until the next expression): one redraw less per game.


class AttractAttention(Behaviour):
    action = "attract_attention"

    def __init__(self, params: AttractParams, rng: random.Random) -> None:
        super().__init__()
        self.params = params
        self.rng = rng
        self.utterance = ""
        self.calls = 0
        self._near_at_start = False
        self._stage = 0
        self._quiet_since: float | None = None

    def _start(self, ctx: Context) -> None:
        self.calls = 0
        self._near_at_start = ctx.position is UserPosition.NEAR
        ctx.robot.leds.set_heart(RGB(255, 0, 0), 120.0)
        self._call(ctx)

    def _call(self, ctx: Context) -> None:
        robot = ctx.robot
        self.utterance = self.rng.choice(self.params.utterances)
        robot.speaker.say(self.utterance, self.params.language)
        self.calls += 1
        if self.params.gesture:
            robot.servos.move(self._wave_targets(robot, up=True))
        self._stage = 1 if self.params.gesture else 2

    @staticmethod
    def _wave_targets(robot: Robot, *, up: bool) -> dict[str, float]:
        targets: dict[str, float] = {}
        joints = robot.servos.joints
        if "right_arm" in joints:
            cfg = joints["right_arm"]
            targets["right_arm"] = min(cfg.max_deg, 120.0) if up else cfg.rest_deg
        if "head_pan" in joints:
            cfg = joints["head_pan"]
            targets["head_pan"] = min(cfg.max_deg, 20.0) if up else cfg.rest_deg
        return targets

    def _tick(self, ctx: Context) -> Status:
        robot = ctx.robot
        if self.params.until_near and not self._near_at_start and ctx.position is UserPosition.NEAR:
            self.completed = True
            self.reason = "the user is here"
            return Status.DONE
        if self._stage == 1 and not robot.servos.is_moving():
            robot.servos.move(self._wave_targets(robot, up=False))
            self._stage = 2
            return Status.RUNNING
        if self._stage == 2 and not robot.speaker.is_busy and not robot.servos.is_moving():
            self._stage = 3
            self._quiet_since = ctx.now
        if self._stage == 3 and self._quiet_since is not None and ctx.now - self._quiet_since >= self.params.pause_s:
            if self.calls < self.params.repeats:
                self._call(ctx)
                return Status.RUNNING
            self.completed = True
            self.reason = "called"
            return Status.DONE
        return Status.RUNNING

    def _stop(self, ctx: Context) -> None:
        ctx.robot.leds.set_heart(RGB(255, 0, 0), 60.0)


class Sleep(Behaviour):
    action = "sleep"

    def __init__(self, params: SleepParams) -> None:
        super().__init__()
        self.params = params
        self._brightness = 1.0

    def _start(self, ctx: Context) -> None:
        robot = ctx.robot
        self._brightness = robot.leds.state().brightness
        robot.eyes.show(Expression.CLOSED)
        robot.leds.set_brightness(min(self._brightness, self.params.dim_brightness))
        robot.speaker.play(self.params.snore_sound)
        self.lowering = True

    def _tick(self, ctx: Context) -> Status:
        if self.elapsed(ctx) >= self.params.max_s:
            self.completed = True
            self.reason = "slept"
            return Status.DONE
        if (ctx.touched and self.params.wake_on_touch) or (ctx.speech and self.params.wake_on_voice):
            self.reason = "woken up"
            return Status.ABORTED
        if ctx.rested and self.params.wake_when_rested:
            self.completed = True
            self.reason = "rested"
            return Status.DONE
        speaker = ctx.robot.speaker
        if not speaker.is_busy:
            speaker.play(self.params.snore_sound)
        return Status.RUNNING

    def _stop(self, ctx: Context) -> None:
        robot = ctx.robot
        robot.speaker.stop()
        robot.eyes.show(Expression.OPEN)
        robot.leds.set_brightness(self._brightness)
