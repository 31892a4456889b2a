"""The contract every learner follows, so that one runner drives them all.

A learner owns its policy and value function, gathers what it needs from the env step by step,
and updates when it has enough:

    actions = algo.act(obs)                       # exploratory actions for the env
    obs, r, term, trunc, info = env.step(actions)
    algo.process_env_step(obs, r, term, trunc, info)
    if algo.ready():
        stats = algo.update()                     # dict of floats for the logs

``act_deterministic`` is the policy's mean (for evaluation). ``state_dict`` holds only tensors,
numbers, strings, lists and dicts, so checkpoints load with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import torch


class Algorithm(ABC):
    name: ClassVar[str]

    policy: torch.nn.Module
    value: torch.nn.Module

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Exploratory actions ``(num_envs, action_dim)`` for observations ``(num_envs, obs_dim)``."""

    @abstractmethod
    def process_env_step(self, next_obs: np.ndarray, rewards: np.ndarray,
                         terminated: np.ndarray, truncated: np.ndarray,
                         infos: dict[str, Any]) -> None:
        """Record the outcome of the last ``act``."""

    @abstractmethod
    def ready(self) -> bool:
        """Whether ``update`` should run now."""

    @abstractmethod
    def update(self) -> dict[str, float]:
        """Learn from what was gathered; return diagnostics."""

    @torch.no_grad()
    def act_deterministic(self, obs: np.ndarray) -> np.ndarray:
        mean = self.policy(torch.as_tensor(obs, dtype=torch.float32))
        return mean.numpy()

    @abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue learning exactly (weights, optimiser, counters)."""

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None:
        ...
