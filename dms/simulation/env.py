"""A Gymnasium-style environment of the paper's scenario, so other learners can face the same user.

:class:`MiniDmsEnv` follows the Gymnasium API without depending on it: ``reset(seed=...)`` returns
``(observation, info)`` and ``step(action)`` returns ``(observation, reward, terminated,
truncated, info)``. One step is one decision of the robot: the chosen behaviour runs on the fake
robot (the simulated user reacts through the fakes) until the robot must decide again, i.e. the
behaviour ended and a motivation is dominant; time without a dominant motivation passes inside the
step. The reward is the change of wellbeing (drive points) over the step, as in the paper.

- Observation: an integer ``motivation_index * 5 + position_index`` over the decision states
  (motivations as configured, positions absent, far, sitting, near, standing_up); ``info`` also
  gives it decoded (``"state"``) and the ``"action_mask"`` of allowed actions.
- Action: an integer index into :data:`~dms.params.ACTION_NAMES` (play_game, attract_attention,
  sleep). Play game is allowed only when the user is near; an action outside the mask raises
  ``ValueError``.
- The task is continuing: ``terminated`` is always False, and the episode ends with ``truncated``
  after ``episode_s`` simulated seconds.

When Gymnasium is installed, ``observation_space`` and ``action_space`` are
``gymnasium.spaces.Discrete``; otherwise a small stand-in with ``n``, ``sample()`` and ``contains()``.
"""

from __future__ import annotations

import operator
import random
from dataclasses import dataclass
from typing import Any

from dms.loop import DmsLoop
from dms.params import ACTION_NAMES, POSITION_NAMES, DmsParams, PhaseParams
from dms.policy import PolicyBook
from dms.simulation.sources import make_simulated_source
from hal_fakes.robot import fake_robot
from hal_fakes.sim_user import SimParams, SimulatedUser
from mini_hw.clock import SimulatedClock


@dataclass
class DiscreteSpace:
    """Stand-in for ``gymnasium.spaces.Discrete`` when Gymnasium is not installed."""

    n: int
    _rng: random.Random | None = None

    def sample(self) -> int:
        if self._rng is None:
            self._rng = random.Random()
        return self._rng.randrange(self.n)

    def contains(self, x: object) -> bool:
        return isinstance(x, int) and not isinstance(x, bool) and 0 <= x < self.n

    def seed(self, seed: int | None = None) -> None:
        self._rng = random.Random(seed)


def _space(n: int) -> Any:
    try:
        from gymnasium.spaces import Discrete

        return Discrete(n)
    except ImportError:
        return DiscreteSpace(n)


class MiniDmsEnv:
    """The scenario of section 6.3 as an environment (see the module docstring)."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        params: DmsParams | None = None,
        sim: SimParams | None = None,
        *,
        profile: str | None = None,
        perception: str = "oracle",
        episode_s: float = 3600.0,
        max_ticks_per_step: int = 100_000,
    ) -> None:
        self.params = params if params is not None else DmsParams()
        self.sim = sim if sim is not None else SimParams()
        self.profile_name = profile if profile is not None else self.sim.profile
        if self.profile_name not in self.sim.profiles:
            raise ValueError(f"unknown user profile {self.profile_name!r} (profiles: {', '.join(self.sim.profiles)})")
        if not episode_s > 0:
            raise ValueError(f"episode_s must be > 0, got {episode_s}")
        self.perception = perception
        self.episode_s = float(episode_s)
        self.max_ticks_per_step = max_ticks_per_step
        self.motivations = self.params.motivations
        self.observation_space = _space(len(self.motivations) * len(POSITION_NAMES))
        self.action_space = _space(len(ACTION_NAMES))
        self._loop: DmsLoop | None = None
        self._user: SimulatedUser | None = None
        self._robot: Any = None
        self._clock = SimulatedClock()
        self._t0 = 0.0
        self._done = False

    # -- encoding --------------------------------------------------------------------------------
    def encode(self, motivation: str, position: str) -> int:
        return self.motivations.index(motivation) * len(POSITION_NAMES) + POSITION_NAMES.index(position)

    def decode(self, observation: int) -> tuple[str, str]:
        m, p = divmod(int(observation), len(POSITION_NAMES))
        return self.motivations[m], POSITION_NAMES[p]

    def action_mask(self, motivation: str, position: str) -> list[bool]:
        allowed = self.params.learning.allowed[position]
        return [a in allowed for a in ACTION_NAMES]

    # -- the API ---------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[int, dict[str, Any]]:
        self.close()
        seed = seed if seed is not None else random.randrange(2**31)
        self._clock = SimulatedClock()
        self._robot = fake_robot(self._clock)
        self._robot.open()
        profile = self.sim.profiles[self.profile_name]
        self._user = SimulatedUser(self._robot, profile, seed=seed * 2 + 1, name=self.profile_name,
                                   room_distance_m=self.sim.room_distance_m,
                                   seated_distance_m=self.sim.seated_distance_m)  # fmt: skip
        self._user.robot_utterances = frozenset(self.params.behaviours.attract_attention.utterances)
        source = make_simulated_source(self.perception, self._robot, self._user, self._clock,
                                       confirm_s=self.params.confirm_s, frame_rate=1.0 / self.params.tick_s,
                                       seed=seed)  # fmt: skip
        self._loop = DmsLoop(self._robot, source, self.params, policies=PolicyBook(self.params),
                             user_id=self.profile_name, rng=random.Random(seed * 2), advance_schedule=False,
                             external_decisions=True)  # fmt: skip
        self._loop.set_phase(PhaseParams("environment", self.episode_s / 60.0, 0.0, 1.0))
        self._t0 = self._clock.now()
        self._loop.tick()
        truncated = self._run_to_decision()
        obs, info = self._observe()
        self._done = truncated
        info["truncated_at_reset"] = truncated
        return obs, info

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        loop = self._require_loop()
        if self._done or loop.pending is None:
            raise RuntimeError("the episode is over: call reset()")
        try:
            index = operator.index(action)  # int, numpy integers (gymnasium's sample()), not floats
        except TypeError:
            raise ValueError(f"action must be an integer in [0, {len(ACTION_NAMES)}), got {action!r}") from None
        if not 0 <= index < len(ACTION_NAMES):
            raise ValueError(f"action must be an integer in [0, {len(ACTION_NAMES)}), got {action!r}")
        wb0 = self._wellbeing()
        loop.act(ACTION_NAMES[index])
        truncated = self._run_to_decision()
        reward = self._wellbeing() - wb0
        self._done = truncated
        obs, info = self._observe()
        return obs, reward, False, truncated, info

    def close(self) -> None:
        if self._loop is not None:
            self._loop.stop()
            self._loop = None
        if self._robot is not None:
            self._robot.close()
            self._robot = None

    # -- internals -------------------------------------------------------------------------------
    def _require_loop(self) -> DmsLoop:
        if self._loop is None:
            raise RuntimeError("call reset() first")
        return self._loop

    def _wellbeing(self) -> float:
        loop = self._require_loop()
        return self.params.wellbeing_ideal - sum(d.value for d in loop.drives)

    def _run_to_decision(self) -> bool:
        """Tick until a decision is pending; True when the episode's time ran out first."""
        loop = self._require_loop()
        assert self._user is not None
        tick_s = self.params.tick_s
        for _ in range(self.max_ticks_per_step):
            if loop.pending is not None and loop.behaviour is None:
                return self._clock.now() - self._t0 >= self.episode_s
            if self._clock.now() - self._t0 >= self.episode_s:
                return True
            self._clock.advance(tick_s)
            self._user.update(self._clock.now())
            loop.tick()
        raise RuntimeError(f"no decision within {self.max_ticks_per_step} ticks")

    def _observe(self) -> tuple[int, dict[str, Any]]:
        loop = self._require_loop()
        if loop.pending is None:
            # Out of time while idle: report the last position with the first motivation.
            m, p = self.motivations[0], loop.position.value
        else:
            m, p = loop.pending[0], loop.pending[1].value
        info = {
            "state": (m, p),
            "action_mask": self.action_mask(m, p),
            "t_s": self._clock.now() - self._t0,
            "drives": {d.params.name: d.value for d in loop.drives},
            "wellbeing_pct": 100.0 * self._wellbeing() / self.params.wellbeing_ideal,
        }
        return self.encode(m, p), info
