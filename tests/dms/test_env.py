"""The Gymnasium-style environment."""

from __future__ import annotations

import random

import numpy as np
import pytest

from dms.params import ACTION_NAMES
from dms.simulation.env import MiniDmsEnv


def test_reset_and_step() -> None:
    env = MiniDmsEnv(episode_s=1800.0)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and env.decode(obs) == info["state"]
    rng = random.Random(0)
    total = 0.0
    steps = 0
    truncated = False
    while not truncated:
        allowed = [i for i, ok in enumerate(info["action_mask"]) if ok]
        assert allowed
        obs, reward, terminated, truncated, info = env.step(rng.choice(allowed))
        assert terminated is False and isinstance(reward, float)
        total += reward
        steps += 1
    assert steps > 5 and info["t_s"] >= 1800.0
    with pytest.raises(RuntimeError):
        env.step(1)
    env.close()


def test_same_seed_same_episode() -> None:
    def episode(seed: int) -> list[tuple[int, float]]:
        env = MiniDmsEnv(episode_s=900.0)
        _, info = env.reset(seed=seed)
        out = []
        truncated = False
        while not truncated:
            action = max(i for i, ok in enumerate(info["action_mask"]) if ok)
            obs, r, _, truncated, info = env.step(action)
            out.append((obs, round(r, 9)))
        env.close()
        return out

    assert episode(4) == episode(4)


def test_masked_actions_are_rejected() -> None:
    env = MiniDmsEnv(episode_s=600.0)
    _, info = env.reset(seed=0)
    if info["state"][1] != "near":
        with pytest.raises(ValueError, match="not allowed"):
            env.step(ACTION_NAMES.index("play_game"))
    with pytest.raises(ValueError):
        env.step(7)
    env.close()
    with pytest.raises(ValueError, match="profile"):
        MiniDmsEnv(profile="ghost")


def test_play_game_when_near_satiates_interaction() -> None:
    """A learner can find the paper's policy: call the user, then play."""
    env = MiniDmsEnv(episode_s=3600.0)
    _, info = env.reset(seed=1)
    rewards = []
    truncated = False
    while not truncated:
        m, p = info["state"]
        action = ("play_game" if p == "near" else "attract_attention") if m == "social" else "sleep"
        _, r, _, truncated, info = env.step(ACTION_NAMES.index(action))
        if action == "play_game":
            rewards.append(r)
    assert rewards and max(rewards) > 10.0
    env.close()


def test_with_gymnasium_spaces() -> None:
    gymnasium = pytest.importorskip("gymnasium")
    env = MiniDmsEnv(episode_s=600.0)
    assert isinstance(env.action_space, gymnasium.spaces.Discrete) and env.action_space.n == 3
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    env.action_space.seed(0)
    truncated = False
    while not truncated:
        action = env.action_space.sample(mask=np.array(info["action_mask"], dtype=np.int8))
        obs, _, _, truncated, info = env.step(action)  # a numpy integer
        assert env.observation_space.contains(obs)
    env.close()


def test_stand_in_space_without_gymnasium() -> None:
    from dms.simulation.env import DiscreteSpace

    space = DiscreteSpace(3)
    space.seed(1)
    assert all(space.contains(space.sample()) for _ in range(20))
    assert not space.contains(3) and not space.contains(True) and not space.contains(1.0)


def test_registered_gymnasium_env_passes_the_passive_checker() -> None:
    """``gymnasium.make`` wraps the env in Gymnasium's passive checker, which checks the first
    reset and step against the spaces; ``check_env`` itself steps with unmasked random actions,
    which this env rejects by design (Play game only when the user is near)."""
    gymnasium = pytest.importorskip("gymnasium")
    import warnings

    import dms.simulation.gym_env  # noqa: F401 - registers MiniDms-v0

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any complaint of the checker fails the test
        env = gymnasium.make("MiniDms-v0", episode_s=600.0)
        assert isinstance(env.unwrapped, gymnasium.Env)
        first, info = env.reset(seed=5)
        again, info = env.reset(seed=5)
        assert first == again
        env.action_space.seed(1)
        truncated = False
        while not truncated:
            action = env.action_space.sample(mask=np.array(info["action_mask"], dtype=np.int8))
            obs, reward, terminated, truncated, info = env.step(action)
            assert env.observation_space.contains(obs) and not terminated
            assert isinstance(reward, float)
    env.close()
