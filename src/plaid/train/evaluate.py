"""Evaluation: does the biped cross the terrain? And the paper's score beside it.

Each episode runs on its own terrain from a fixed seed, all in parallel, with the policy's mean
action, on the task's full ranges (no curriculum level, no stall termination); an episode that
has ended is stepped no more (the env's ``autoreset=False``), so falls cost nothing after. Per
task:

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
from typing import Callable, Sequence

import numpy as np

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.runtime import torch_threads
from plaid.task.reward import TERMS
from plaid.train.selection import better  # noqa: F401 (re-exported: docs/DECISIONS.md)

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
        "falls": [bool(v) for v in fell],
        "distances": [round(float(d), 3) for d in distance],
    }


class Evaluator:
    """Evaluates policies on the same ``episodes`` terrains of each task every time.

    ``task`` is one task or several: several are evaluated in one pass, one env with the
    episodes of every task stepping together (all cores busy, one env step for all), each task's
    episodes on exactly the terrains and starts a one-task evaluator with the same seed gives
    them, and the policy called on each task's block of observations alone, so that every number
    is the same as task by task. ``__call__`` evaluates the one task, :meth:`evaluate` every task
    (task -> result).

    ``episodes`` may also give each task's count (a sequence as long as ``task``), and a task
    may then come more than once: each entry is a *block* of the pass, and
    :meth:`evaluate_blocks` evaluates a policy of its own on each, so that several policies
    (the stages of a chain) are scored in one pass, every number the one an evaluator of that
    block alone gives."""

    def __init__(self, env_config: EnvConfig, task: str | Sequence[str],
                 episodes: int | Sequence[int] = 10, seconds: float = 100.0, seed: int = 1000,
                 num_threads: int = 0, success_fraction: float = SUCCESS_FRACTION,
                 torch_threads: int = 1):
        self.tasks = (task,) if isinstance(task, str) else tuple(task)
        counts = (episodes,) * len(self.tasks) if isinstance(episodes, (int, np.integer)) \
            else tuple(episodes)
        if not self.tasks:
            raise ValueError("tasks must be one or more tasks, got none")
        if len(counts) != len(self.tasks):
            raise ValueError(f"episodes must be one count or one per task ({len(self.tasks)}), "
                             f"got {len(counts)}")
        if any(isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 1
               for c in counts):
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        if isinstance(episodes, (int, np.integer)) and len(set(self.tasks)) != len(self.tasks):
            raise ValueError(f"tasks must be distinct, got {list(self.tasks)} (a task evaluated "
                             f"twice needs a count per task: each is then a block of its own)")
        if round(seconds * env_config.control_hz) < 1:
            raise ValueError(f"evaluation episodes must last at least one control step "
                             f"(1/{env_config.control_hz:g} s), got {seconds} s")
        if not 0.0 <= success_fraction <= 1.0:
            raise ValueError(f"success_fraction must be in [0, 1], got {success_fraction}")
        # terrain_params belong to the env's own terrain; every other task gets its defaults
        config = dataclasses.replace(env_config.for_evaluation(), episode_seconds=seconds)
        if env_config.terrain not in self.tasks:
            config = config.on_terrain(self.tasks[0])
        self.success_fraction = success_fraction
        self.counts = tuple(int(c) for c in counts)
        """Episodes of each block (each entry of ``tasks``)."""
        edges = np.cumsum((0,) + self.counts)
        self.blocks = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
        """Each block's envs."""
        self.env = BipedVectorEnv(int(edges[-1]), config,
                                  terrains_per_env=[t for t, c in zip(self.tasks, self.counts)
                                                    for _ in range(c)],
                                  num_threads=num_threads, seed=seed,
                                  seed_keys=[k for c in self.counts for k in range(c)],
                                  autoreset=False)
        self.seed = seed
        self.torch_threads = int(torch_threads)
        """PyTorch threads while evaluating (1: see :meth:`evaluate`)."""
        self.task = self.tasks[0]
        self.episodes = self.counts[0]

    def __call__(self, policy: Policy, record: bool = False) -> dict:
        """The result of the one task (see :meth:`evaluate` for several)."""
        if len(self.tasks) > 1:
            raise ValueError(f"this evaluator has {len(self.tasks)} tasks; use evaluate()")
        return self.evaluate(policy, record)[self.task]

    def evaluate(self, policy: Policy, record: bool = False,
                 seed: int | None = None) -> dict[str, dict]:
        """Run every episode of every task at once; task -> its result. ``seed`` gives the
        terrains and starts (default: the evaluator's own seed).

        PyTorch runs on ``torch_threads`` (1) meanwhile, the caller's setting restored after:
        a second PyTorch thread spins against ``mujoco.batch``'s threads between the policy's
        small products, which made scoring 1.3x slower (docs/DECISIONS.md), and a fixed count
        makes an evaluation's numbers the same whatever the caller's."""
        if len(set(self.tasks)) != len(self.tasks):
            raise ValueError(f"tasks {list(self.tasks)} repeat; use evaluate_blocks()")
        results = self.evaluate_blocks([policy] * len(self.tasks), record, seed)
        return dict(zip(self.tasks, results))

    def evaluate_blocks(self, policies: Sequence[Policy], record: bool = False,
                        seed: int | None = None) -> list[dict]:
        """Each block's result, its episodes acted on by its own policy (``policies``, one per
        block, in order), all in one pass; see :meth:`evaluate`."""
        if len(policies) != len(self.blocks):
            raise ValueError(f"one policy per block: {len(self.blocks)} blocks, got "
                             f"{len(policies)} policies")
        with torch_threads(self.torch_threads):
            return self._evaluate(list(policies), record,
                                  self.seed if seed is None else int(seed))

    def _evaluate(self, policies: list[Policy], record: bool, seed: int) -> list[dict]:
        env, blocks = self.env, self.blocks
        n = env.num_envs
        obs, _ = env.reset(seed=seed)
        max_steps = env.config.max_episode_steps
        alive = np.ones(n, dtype=bool)
        total = np.zeros(n)
        terms = {k: np.zeros(n) for k in TERMS}
        steps = np.zeros(n, dtype=np.int64)
        fell = np.zeros(n, dtype=bool)
        x_start = env.qpos()[:, 0].copy()
        x_end = x_start.copy()
        trajectory = [env.qpos()] if record else None
        profiles = list(env.profiles)
        for _ in range(max_steps):
            actions = np.concatenate([p(obs[b]) for p, b in zip(policies, blocks)]) \
                if len(blocks) > 1 else policies[0](obs)
            obs, reward, terminated, truncated, info = env.step(actions)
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
        results = []
        for task, episodes, b in zip(self.tasks, self.counts, blocks):
            result = {
                "task": task,
                "episodes": episodes,
                **locomotion_measures(fell[b], (x_end - x_start)[b], seconds[b],
                                      env.config.episode_seconds, env.config.reward.target_speed,
                                      self.success_fraction),
                "score": float(scores[b].mean()),
                "score_std": float(scores[b].std()),
                "seconds": float(seconds[b].mean()),
                "scores": [round(float(s), 4) for s in scores[b]],
                "terms": {k: float((v[b] / np.maximum(steps[b], 1)).mean())
                          for k, v in terms.items()},
            }
            if record:
                result["trajectory"] = np.stack(trajectory, axis=1)[b]  # (episodes, T + 1, 14)
                result["profiles"] = profiles[b]
            results.append(result)
        return results
