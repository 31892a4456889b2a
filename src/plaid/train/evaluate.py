"""Evaluation: does the biped cross the terrain? And the paper's score beside it.

Each episode runs on its own terrain from a fixed seed, all in parallel, with the policy's mean
action, on the task's full ranges (no curriculum level, no stall termination). Per task:

* ``success``: the fraction of episodes that covered at least ``success_fraction`` of the
  distance the target speed covers in the episode (80 m in 100 s at 1 m/s) without falling,
  with a 95 % Wilson interval ``success_ci``;
* ``fall_rate`` (and ``fall_rate_ci``), ``distance`` (mean metres walked, until the fall if
  there was one) and ``speed`` (mean forward speed while upright);
* ``score``, the paper's measure: the mean over episodes of (sum of rewards until the end) /
  (steps in 100 s), so a fall at 50 s caps that episode's score at about half. It can be earned
  by imitating the clip on the spot, so it never stands alone.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from plaid.envs.vector import BipedVectorEnv, EnvConfig
from plaid.task.reward import TERMS

Policy = Callable[[np.ndarray], np.ndarray]

SUCCESS_FRACTION = 0.8
"""Default share of target_speed x episode length an episode must cover to succeed."""


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % for z = 1.96)."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, float(centre - half)), min(1.0, float(centre + half))


def better(candidate: tuple[float, float], best: tuple[float, float]) -> bool:
    """Whether an evaluation's (success, score) beats the best so far: success first, the
    paper's score breaking ties. Standing still succeeds nowhere, so it never wins on score."""
    return candidate > best


def locomotion_measures(fell: np.ndarray, distance: np.ndarray, upright_seconds: np.ndarray,
                        episode_seconds: float, target_speed: float,
                        success_fraction: float = SUCCESS_FRACTION) -> dict:
    """Success, falls, distance and speed of finished episodes (one entry each)."""
    fell = np.asarray(fell, dtype=bool)
    distance = np.asarray(distance, dtype=float)
    n = len(fell)
    success = ~fell & (distance >= success_fraction * target_speed * episode_seconds)
    return {
        "success": float(success.mean()),
        "success_ci": list(wilson_interval(int(success.sum()), n)),
        "fall_rate": float(fell.mean()),
        "fall_rate_ci": list(wilson_interval(int(fell.sum()), n)),
        "distance": float(distance.mean()),
        "speed": float((distance / np.maximum(upright_seconds, 1e-9)).mean()),
        "successes": [bool(v) for v in success],
        "distances": [round(float(d), 3) for d in distance],
    }


class Evaluator:
    """Evaluates policies on the same ``episodes`` terrains of ``task`` every time."""

    def __init__(self, env_config: EnvConfig, task: str, episodes: int = 10,
                 seconds: float = 100.0, seed: int = 1000, num_threads: int = 0,
                 success_fraction: float = SUCCESS_FRACTION):
        if episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        if round(seconds * env_config.control_hz) < 1:
            raise ValueError(f"evaluation episodes must last at least one control step "
                             f"(1/{env_config.control_hz:g} s), got {seconds} s")
        if not 0.0 <= success_fraction <= 1.0:
            raise ValueError(f"success_fraction must be in [0, 1], got {success_fraction}")
        config = dataclasses.replace(env_config.for_evaluation(), terrain=task,
                                     episode_seconds=seconds,
                                     terrain_params=env_config.terrain_params
                                     if task == env_config.terrain else {})
        self.success_fraction = success_fraction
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
        seconds = steps * env.config.control_dt
        result = {
            "task": self.task,
            "episodes": n,
            **locomotion_measures(fell, x_end - x_start, seconds, env.config.episode_seconds,
                                  env.config.reward.target_speed, self.success_fraction),
            "score": float(scores.mean()),
            "score_std": float(scores.std()),
            "seconds": float(seconds.mean()),
            "scores": [round(float(s), 4) for s in scores],
            "terms": {k: float((v / np.maximum(steps, 1)).mean()) for k, v in terms.items()},
        }
        if record:
            result["trajectory"] = np.stack(trajectory, axis=1)  # (episodes, T + 1, 14)
            result["profiles"] = profiles
        return result
