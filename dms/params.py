"""Every number of the decision-making system, with the paper's values as defaults.

The ``[dms]`` table of the robot config is built into :class:`DmsParams` with
``RobotConfig.section("dms", DmsParams)``; nested tables (``[[dms.drives]]``, ``[[dms.phases]]``,
``[dms.behaviours]``...) map onto the nested dataclasses below. Nothing in :mod:`dms` hard-codes a
rate, a level or a duration: it reads them from here. Section numbers refer to the paper in
``shared/seed/paper-bio-inspired-dms-mini.txt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

StimulusWhen = Literal["user_present", "user_absent", "never"]
ACTION_NAMES: tuple[str, ...] = ("play_game", "attract_attention", "sleep")
POSITION_NAMES: tuple[str, ...] = ("absent", "far", "sitting", "near", "standing_up")


def _finite(name: str, value: float, *, minimum: float | None = None, strict: bool = False) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value}")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum}, got {value}")


@dataclass(frozen=True)
class DriveParams:
    """One drive (a need) and the motivation it feeds (Table 2 and Equation (1)).

    The drive rises by ``rise_points`` every ``rise_period_s`` (integrated continuously, so
    ``rise_points / rise_period_s`` per second), saturates at ``maximum`` and is 0 at best. While
    the action named ``lowered_by`` runs, it falls by ``fall_points`` every ``rise_period_s``
    instead (Sleep for Rest). When the action named ``reset_by`` completes, it is set to 0 (Play
    game for Interaction). Each time it reaches 0 it stays there ``satisfaction_s`` seconds before
    rising again. Its motivation is ``M = 0`` when ``D < activation_level``, else
    ``M = D + stimulus`` when the stimulus condition holds, ``M = D`` otherwise.
    """

    name: str
    motivation: str
    maximum: float
    rise_points: float
    rise_period_s: float
    satisfaction_s: float
    activation_level: float
    stimulus: float = 5.0
    stimulus_when: StimulusWhen = "never"
    reset_by: str | None = None
    lowered_by: str | None = None
    fall_points: float = 0.0
    initial: float = 0.0
    start_satiated: bool = True
    """At start the drive is satiated (Figure 5, interval [a, b)): it holds 0 for its satisfaction time."""

    def __post_init__(self) -> None:
        if not self.name or not self.motivation:
            raise ValueError("a drive needs a name and a motivation name")
        _finite(f"drive {self.name!r} maximum", self.maximum, minimum=0.0, strict=True)
        _finite(f"drive {self.name!r} rise_points", self.rise_points, minimum=0.0)
        _finite(f"drive {self.name!r} rise_period_s", self.rise_period_s, minimum=0.0, strict=True)
        _finite(f"drive {self.name!r} satisfaction_s", self.satisfaction_s, minimum=0.0)
        _finite(f"drive {self.name!r} activation_level", self.activation_level, minimum=0.0)
        _finite(f"drive {self.name!r} stimulus", self.stimulus)
        _finite(f"drive {self.name!r} fall_points", self.fall_points, minimum=0.0)
        _finite(f"drive {self.name!r} initial", self.initial, minimum=0.0)
        if self.initial > self.maximum:
            raise ValueError(f"drive {self.name!r} initial {self.initial} is above its maximum {self.maximum}")
        for key, action in (("reset_by", self.reset_by), ("lowered_by", self.lowered_by)):
            if action is not None and action not in ACTION_NAMES:
                raise ValueError(f"drive {self.name!r} {key} must be one of {', '.join(ACTION_NAMES)}, got {action!r}")
        if self.lowered_by is not None and self.fall_points <= 0:
            raise ValueError(f"drive {self.name!r} is lowered_by {self.lowered_by!r} but its fall_points is 0")

    @property
    def rise_per_s(self) -> float:
        return self.rise_points / self.rise_period_s

    @property
    def fall_per_s(self) -> float:
        return self.fall_points / self.rise_period_s


def paper_drives() -> tuple[DriveParams, ...]:
    """Interaction/Social and Rest/Relax as in section 6.1.1 and Table 2."""
    return (
        DriveParams(
            name="interaction",
            motivation="social",
            maximum=90.0,
            rise_points=1.0,
            rise_period_s=5.0,
            satisfaction_s=60.0,
            activation_level=20.0,
            stimulus=5.0,
            stimulus_when="user_present",
            reset_by="play_game",
        ),
        DriveParams(
            name="rest",
            motivation="relax",
            maximum=100.0,
            rise_points=0.8,
            rise_period_s=5.0,
            satisfaction_s=10.0,
            activation_level=10.0,
            stimulus=5.0,
            stimulus_when="user_absent",
            lowered_by="sleep",
            fall_points=2.4,
        ),
    )


@dataclass(frozen=True)
class PhaseParams:
    """One session of the experiment (section 6.3): its length, learning rate and temperature."""

    name: str
    duration_min: float
    alpha: float
    temperature: float

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("a phase needs a name")
        _finite(f"phase {self.name!r} duration_min", self.duration_min, minimum=0.0)
        _finite(f"phase {self.name!r} alpha", self.alpha, minimum=0.0)
        if self.alpha > 1:
            raise ValueError(f"phase {self.name!r} alpha must be in [0, 1], got {self.alpha}")
        _finite(f"phase {self.name!r} temperature", self.temperature, minimum=0.0, strict=True)

    @property
    def duration_s(self) -> float:
        return self.duration_min * 60.0

    @property
    def exploring(self) -> bool:
        """A learning session (alpha > 0), as opposed to the exploitation phase."""
        return self.alpha > 0


def paper_phases() -> tuple[PhaseParams, ...]:
    return (
        PhaseParams("exploration_1", 180.0, 0.8, 100.0),
        PhaseParams("exploration_2", 90.0, 0.45, 100.0),
        PhaseParams("exploration_3", 60.0, 0.1, 100.0),
        PhaseParams("exploitation", 40.0, 0.0, 0.1),
    )


@dataclass(frozen=True)
class InnateValue:
    """An innate behaviour (section 4): initial Q for ``action`` in (``motivation``, ``position``).

    ``position`` may be ``"*"`` for every position where the action is allowed.
    """

    motivation: str
    position: str
    action: str
    q: float

    def __post_init__(self) -> None:
        if self.position != "*" and self.position not in POSITION_NAMES:
            raise ValueError(f"innate value position must be '*' or one of {', '.join(POSITION_NAMES)}")
        if self.action not in ACTION_NAMES:
            raise ValueError(f"innate value action must be one of {', '.join(ACTION_NAMES)}, got {self.action!r}")
        _finite("innate value q", self.q)


@dataclass(frozen=True)
class LearningParams:
    """Q-learning (section 4): discount, initial values, which actions each position allows."""

    gamma: float = 0.8
    initial_q: float = 0.0
    """All Q values start equal (the robot learns from scratch)."""
    innate: tuple[InnateValue, ...] = ()
    allowed: dict[str, tuple[str, ...]] = field(
        default_factory=lambda: {
            "absent": ("attract_attention", "sleep"),
            "far": ("attract_attention", "sleep"),
            "sitting": ("attract_attention", "sleep"),
            "near": ("play_game", "attract_attention", "sleep"),
            "standing_up": ("attract_attention", "sleep"),
        }
    )
    """Section 6.2: Play game only when the user is near."""
    no_dominant: Literal["idle", "zero", "wait"] = "idle"
    """What a state without a dominant motivation is worth when bootstrapping. ``idle``: the robot
    idles there (the pseudo-action ``none``) and the value of idling is learned like any other,
    with the wellbeing change over the idle time as reward, so every second of drive rise is
    charged to some transition. ``zero``: such states are worth ``no_dominant_value`` (docs/dms.md
    explains why that biases the policy against actions that satiate a drive). ``wait``: no
    such state in the Q-table (the paper's states are only (dominant motivation, position)): an
    action after which no motivation is dominant is learned when the next decision is taken, its
    reward the wellbeing change up to then and its next state that decision's state."""
    no_dominant_value: float = 0.0
    """With ``no_dominant = "zero"``: the value of a state without a dominant motivation."""

    def __post_init__(self) -> None:
        _finite("gamma", self.gamma, minimum=0.0)
        if self.gamma > 1:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        _finite("initial_q", self.initial_q)
        _finite("no_dominant_value", self.no_dominant_value)
        for position in POSITION_NAMES:
            actions = self.allowed.get(position)
            if not actions:
                raise ValueError(f"allowed.{position}: at least one action must be allowed in every position")
            for action in actions:
                if action not in ACTION_NAMES:
                    raise ValueError(
                        f"allowed.{position}: unknown action {action!r} (known: {', '.join(ACTION_NAMES)})"
                    )
        unknown = sorted(set(self.allowed) - set(POSITION_NAMES))
        if unknown:
            raise ValueError(f"allowed: unknown positions {unknown} (known: {', '.join(POSITION_NAMES)})")


@dataclass(frozen=True)
class PlayGameParams:
    """The Play game behaviour: a game of questions on the tablet (assumed; the paper gives none)."""

    questions: int = 5
    answer_timeout_s: float = 30.0
    """A question nobody answers in this time ends the game unfinished."""
    feedback: bool = True
    """Say "well done" / "not quite" after each answer."""

    def __post_init__(self) -> None:
        if self.questions < 1:
            raise ValueError(f"questions must be >= 1, got {self.questions}")
        _finite("answer_timeout_s", self.answer_timeout_s, minimum=0.0, strict=True)


@dataclass(frozen=True)
class AttractParams:
    """The Attract attention behaviour: one of the paper's utterances, a wave, then a short wait."""

    utterances: tuple[str, ...] = (
        "Someone wants to play with me?",
        "There is someone out there?",
        "Do not go and play with me",
    )
    language: str = "en"
    pause_s: float = 8.0
    """After each utterance and its gesture, the robot waits this long for a reaction."""
    repeats: int = 4
    """How many utterances (each followed by its pause) one Attract attention makes at most
    ("Mini uses utterances to convince the user to play with it")."""
    until_near: bool = True
    """End as soon as the user arrives near (when they were not near at the start)."""
    gesture: bool = True

    def __post_init__(self) -> None:
        if not self.utterances or not all(u.strip() for u in self.utterances):
            raise ValueError("attract attention needs at least one non-empty utterance")
        _finite("pause_s", self.pause_s, minimum=0.0)
        if self.repeats < 1:
            raise ValueError(f"repeats must be >= 1, got {self.repeats}")


@dataclass(frozen=True)
class SleepParams:
    """The Sleep behaviour: eyes closed, LEDs dimmed, snoring, for up to ``max_s``."""

    max_s: float = 60.0
    wake_when_rested: bool = False
    """End the nap as soon as every drive it lowers is back at 0 (the paper runs the full 60 s)."""
    wake_on_touch: bool = True
    wake_on_voice: bool = False
    snore_sound: str = "snore"
    dim_brightness: float = 0.1

    def __post_init__(self) -> None:
        _finite("max_s", self.max_s, minimum=0.0, strict=True)
        if not 0.0 <= self.dim_brightness <= 1.0:
            raise ValueError(f"dim_brightness must be in [0, 1], got {self.dim_brightness}")


@dataclass(frozen=True)
class BehaviourParams:
    play_game: PlayGameParams = field(default_factory=PlayGameParams)
    attract_attention: AttractParams = field(default_factory=AttractParams)
    sleep: SleepParams = field(default_factory=SleepParams)


@dataclass(frozen=True)
class DmsParams:
    """The ``[dms]`` config table."""

    drives: tuple[DriveParams, ...] = field(default_factory=paper_drives)
    phases: tuple[PhaseParams, ...] = field(default_factory=paper_phases)
    learning: LearningParams = field(default_factory=LearningParams)
    behaviours: BehaviourParams = field(default_factory=BehaviourParams)
    tick_s: float = 1.0
    """Period of the decision loop (the trace has one row per tick)."""
    confirm_s: float = 10.0
    """Confirmation delay of the sitting / standing-up transitions (section 6.1.2)."""
    interrupt_on_dominant_change: bool = False
    """End the running behaviour (a decision point) when the dominant motivation changes."""
    interrupt_on_positions: tuple[str, ...] = ("sitting", "standing_up")
    """End the running behaviour (and decide again) when the user's position changes to one of
    these. Section 6.1.2 introduces *sitting* and *standing up* "as a mechanism to let the robot
    react to two user's action that affect the robot and the interaction": the robot reacts when
    the user starts to sit down or to stand up. ``[]``: behaviours always run to their end."""

    def __post_init__(self) -> None:
        if not self.drives:
            raise ValueError("at least one drive is needed")
        names = [d.name for d in self.drives]
        motivations = [d.motivation for d in self.drives]
        if len(set(names)) != len(names):
            raise ValueError(f"drive names must be unique, got {names}")
        if len(set(motivations)) != len(motivations):
            raise ValueError(f"motivation names must be unique, got {motivations}")
        if "none" in motivations:
            raise ValueError("'none' is reserved for 'no dominant motivation'")
        if not self.phases:
            raise ValueError("at least one phase is needed")
        phase_names = [p.name for p in self.phases]
        if len(set(phase_names)) != len(phase_names):
            raise ValueError(f"phase names must be unique, got {phase_names}")
        _finite("tick_s", self.tick_s, minimum=0.0, strict=True)
        _finite("confirm_s", self.confirm_s, minimum=0.0)
        for position in self.interrupt_on_positions:
            if position not in POSITION_NAMES:
                raise ValueError(
                    f"interrupt_on_positions: unknown position {position!r} (known: {', '.join(POSITION_NAMES)})"
                )
        for innate in self.learning.innate:
            if innate.motivation not in motivations:
                raise ValueError(f"innate value: unknown motivation {innate.motivation!r} (known: {motivations})")

    @property
    def motivations(self) -> tuple[str, ...]:
        return tuple(d.motivation for d in self.drives)

    @property
    def wellbeing_ideal(self) -> float:
        """Wb_ideal: the sum of the drives' maxima, so Wb runs from 0 (all saturated) to Wb_ideal."""
        return sum(d.maximum for d in self.drives)
