"""Stock RL agents on MiniDms-v0, run by hand (not in the test suite: PyTorch is about 1 GB).

    pip install torch==2.13.0 stable-baselines3 sb3-contrib   # a separate venv is wise
    python benchmarks/check_rl_agents.py [--steps 5000] [--invalid-penalty 0]

Runs Stable-Baselines3's own ``check_env``, then trains PPO, DQN (unmasked: they step with
actions outside the mask, which the env takes as a no-op) and sb3-contrib's MaskablePPO (which
reads ``env.action_masks()``) for ``--steps`` steps each, and prints the mean wellbeing of three
greedy one-hour episodes and how many of their actions were outside the mask. Numbers in
docs/simulation.md.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium
import numpy as np
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.env_checker import check_env

import dms.simulation.gym_env  # noqa: F401 - registers MiniDms-v0


def evaluate(model: Any, masked: bool, episodes: int = 3) -> tuple[float, int, int]:
    env = gymnasium.make("MiniDms-v0", episode_s=3600.0)  # the plain outcome: no penalty
    wellbeing: list[float] = []
    invalid = steps = 0
    for seed in range(episodes):
        obs, info = env.reset(seed=1000 + seed)
        done = False
        while not done:
            kwargs = {"action_masks": np.array(info["action_mask"])} if masked else {}
            action, _ = model.predict(obs, deterministic=True, **kwargs)
            obs, _, terminated, truncated, info = env.step(action)
            invalid += info["invalid_action"]
            steps += 1
            wellbeing.append(info["wellbeing_pct"])
            done = terminated or truncated
    return sum(wellbeing) / len(wellbeing), invalid, steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--invalid-penalty", type=float, default=0.0, help="the env's invalid_penalty in training")
    parser.add_argument("--agents", default="PPO,DQN,MaskablePPO")
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = gymnasium.make("MiniDms-v0", episode_s=3600.0, invalid_penalty=args.invalid_penalty)
    check_env(env.unwrapped)
    print("stable_baselines3 check_env: ok")
    agents = {
        "PPO": lambda: PPO("MlpPolicy", env, seed=0, n_steps=512, verbose=0),
        "DQN": lambda: DQN("MlpPolicy", env, seed=0, learning_starts=200, verbose=0),
        "MaskablePPO": lambda: MaskablePPO("MlpPolicy", env, seed=0, n_steps=512, verbose=0),
    }
    for name in args.agents.split(","):
        make = agents[name]
        start = time.perf_counter()
        model = make()
        model.learn(total_timesteps=args.steps)
        mean, invalid, steps = evaluate(model, masked=name == "MaskablePPO")
        print(
            f"{name}: {args.steps} steps in {time.perf_counter() - start:.1f} s; greedy evaluation: "
            f"wellbeing {mean:.1f} %, {invalid}/{steps} actions outside the mask"
        )


if __name__ == "__main__":
    main()
