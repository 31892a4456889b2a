"""The paper's evaluation: mean reward per step over 100 s episodes, a fall scoring 0 after it.

Each episode runs on its own terrain from a fixed seed, all in parallel, with the policy's mean
action. ``score`` is the mean over episodes of (sum of rewards until the end) / (steps in 100 s),
so a fall at 50 s caps that episode's score at about half. Also: the fall rate, the distance
walked and the mean speed while upright.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from plaid.envs.vector import BipedVectorEnv, EnvConfig
from plaid.task.reward import TERMS

Policy = Callable[[np.ndarray], np.ndarray]


class Evaluator:
    """Evaluates policies on the same ``episodes`` terrains of ``task`` every time."""

    def __init__(self, env_config: EnvConfig, task: str, episodes: int = 10,
                 seconds: float = 100.0, seed: int = 1000, num_threads: int = 0):
        if episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        if round(seconds * env_config.control_hz) < 1:
            raise ValueError(f"evaluation episodes must last at least one control step "
                             f"(1/{env_config.control_hz:g} s), got {seconds} s")
        config = dataclasses.replace(env_config, terrain=task, episode_seconds=seconds,
                                     terrain_params=env_config.terrain_params
                                     if task == env_config.terrain else {})
        self.env = BipedVectorEnv(episodes, config, num_threads=num_threads, seed=seed)
        self.seed = seed
        self.task = task
        self.episodes = episodes

    def __call__(self, policy: Policy, record: bool = False) -> dict:
        env = self.env
        n = self.episodes
        obs, _ = env.reset(seed=self.seed)
        max_steps = env.config.max_episode_steps
        alive = np.ones(n, dtype=bool)
        total = np.zeros(n)
        terms = {k: np.zeros(n) for k in TERMS}
        steps = np.zeros(n, dtype=np.int64)
        fell = np.zeros(n, dtype=bool)
        x_start = env.qpos()[:, 0].copy()
        x_end = x_start.copy()
        trajectory = [env.qpos()] if record else None
        profiles = list(env.profiles)  # an env that ends is given a new terrain at once
        for _ in range(max_steps):
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += np.where(alive, reward, 0.0)
            for k in TERMS:
                terms[k] += np.where(alive, info[k], 0.0)
            steps += alive
            x_end = np.where(alive, info["x"], x_end)
            fell |= alive & terminated
            alive &= ~(terminated | truncated)
            if record:
                trajectory.append(np.where(alive[:, None], env.qpos(), trajectory[-1]))
            if not alive.any():
                break
        scores = total / max_steps
        distance = x_end - x_start
        seconds = steps * env.config.control_dt
        result = {
            "task": self.task,
            "episodes": n,
            "score": float(scores.mean()),
            "score_std": float(scores.std()),
            "fall_rate": float(fell.mean()),
            "distance": float(distance.mean()),
            "speed": float((distance / np.maximum(seconds, 1e-9)).mean()),
            "seconds": float(seconds.mean()),
            "scores": [round(float(s), 4) for s in scores],
            "terms": {k: float((v / np.maximum(steps, 1)).mean()) for k, v in terms.items()},
        }
        if record:
            result["trajectory"] = np.stack(trajectory, axis=1)  # (episodes, T + 1, 14)
            result["profiles"] = profiles
        return result
