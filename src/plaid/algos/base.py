"""The contract every learner follows, so that one runner drives them all, and the plumbing the
learners share.

A learner owns its policy and value function, gathers what it needs from the env step by step,
and updates when it has enough:

    actions = algo.act(obs)                       # exploratory actions for the env
    obs, r, term, trunc, info = env.step(actions)
    algo.process_env_step(obs, r, term, trunc, info)
    if algo.ready():
        stats = algo.update()                     # dict of floats for the logs

``state_dict`` holds only tensors, numbers, strings, lists and dicts, so checkpoints load with
``torch.load(weights_only=True)``.

What :class:`Algorithm` does for every learner:

* **State I/O**: :meth:`Algorithm.state_dict` saves ``policy``, ``value``, each optimiser of
  :meth:`Algorithm.optimizers` under its key, each integer counter of
  :attr:`Algorithm.counters` under its name, then the learner's :meth:`Algorithm.extra_state`;
  :meth:`Algorithm.load_state_dict` restores them in the same order.
* **Normalisers**: :meth:`Algorithm.feed_normalizers` gives the same observations to both
  networks' observation normalisers.

:class:`BufferedAlgorithm` adds what the learners that keep their data in a
:class:`~plaid.algos.buffers.RingBuffer` share (PTD's replay, distillation's dataset): the
counters of env steps and updates, the normaliser update from the rows gathered since the last
update, and the saved random generator and buffer. :func:`check_finite` is the guard at the end
of every update.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar

import numpy as np
import torch

from plaid.algos.buffers import RingBuffer, rng_from_state, rng_state


class Algorithm(ABC):
    name: ClassVar[str]
    counters: ClassVar[tuple[str, ...]] = ("updates",)
    """Integer attributes saved by :meth:`state_dict` under their own names (``updates``: the
    :meth:`update` calls so far)."""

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

    # --- shared plumbing -----------------------------------------------------------------------

    def zero_counters(self) -> None:
        """Every counter of :attr:`counters` to 0."""
        for counter in self.counters:
            setattr(self, counter, 0)

    def feed_normalizers(self, obs: torch.Tensor) -> None:
        """Both networks' observation normalisers take in ``obs`` ``(n, >= obs_dim)`` (each its
        own leading features), and so does ``actor``'s where a learner trains a copy of the
        policy that the policy averages (PPO's ``policy_average``, PTD's ``actor_average``)."""
        self.policy.update_normalizer(obs)
        self.value.update_normalizer(obs)
        actor = getattr(self, "actor", self.policy)
        if actor is not self.policy:
            actor.update_normalizer(obs)

    # --- persistence ---------------------------------------------------------------------------

    @abstractmethod
    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """The optimisers, each under the key :meth:`state_dict` saves it as."""

    def extra_state(self) -> dict[str, Any]:
        """What the learner saves beside the networks, optimisers and counters."""
        return {}

    def load_extra_state(self, state: Mapping[str, Any]) -> None:
        """Restore what :meth:`extra_state` saved, and drop anything gathered since the last
        update (a state is saved between updates)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue learning exactly (weights, optimiser, counters)."""
        state: dict[str, Any] = {"policy": self.policy.state_dict(),
                                 "value": self.value.state_dict()}
        state.update({key: opt.state_dict() for key, opt in self.optimizers().items()})
        state.update({counter: getattr(self, counter) for counter in self.counters})
        state.update(self.extra_state())
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.policy.load_state_dict(state["policy"])
        self.value.load_state_dict(state["value"])
        for key, opt in self.optimizers().items():
            opt.load_state_dict(state[key])
        for counter in self.counters:
            setattr(self, counter, int(state[counter]))
        self.load_extra_state(state)


class BufferedAlgorithm(Algorithm):
    """A learner that keeps what it gathers in a :class:`RingBuffer` (:attr:`store`, saved under
    :attr:`store_key`) and draws from a numpy generator :attr:`rng` (saved as ``rng``).

    Subclasses set ``store`` and ``rng`` in their constructor, call :meth:`zero_counters`, call
    :meth:`count_env_step` once per env step and :meth:`count_update` at the end of an update.
    """

    counters: ClassVar[tuple[str, ...]] = (
        "updates",  # update() calls
        "grad_steps",  # minibatch gradient steps
        "env_steps",  # rows gathered (all envs)
        "steps_since_update",  # env steps per env since the last update
        "new_since_update",  # rows gathered since the last update (for the normalisers)
    )
    store_key: ClassVar[str]

    store: RingBuffer
    rng: np.random.Generator

    def count_env_step(self, rows: int) -> None:
        """One env step that gathered ``rows`` rows (one per env)."""
        self.env_steps += rows
        self.new_since_update += rows
        self.steps_since_update += 1

    def count_update(self) -> None:
        """One update done: what was gathered since the previous one is counted afresh."""
        self.updates += 1
        self.steps_since_update = 0
        self.new_since_update = 0

    def update_normalizers(self) -> None:
        """Both normalisers take in the observations gathered since the last update."""
        rows = self.store.newest(self.new_since_update)
        if len(rows):
            self.feed_normalizers(torch.from_numpy(self.store.obs[rows]))

    def extra_state(self) -> dict[str, Any]:
        return {"rng": rng_state(self.rng), self.store_key: self.store.state_dict()}

    def load_extra_state(self, state: Mapping[str, Any]) -> None:
        self.rng = rng_from_state(state["rng"])
        self.store.load_state_dict(state[self.store_key])


@functools.cache
def native_bfloat16() -> bool:
    """Whether this CPU multiplies in bfloat16 natively (AVX-512 BF16 or AMX tiles), where an
    update in bfloat16 is faster than in float32. Without those instructions torch emulates
    bfloat16 products and the update is several times slower (docs/DECISIONS.md, "The PPO
    update in bfloat16")."""
    probes = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(getattr(torch.cpu, name, lambda: False)() for name in probes)


def resolve_update_dtype(dtype: str) -> str:
    """``"auto"`` as the dtype it means on this CPU: ``"bfloat16"`` where
    :func:`native_bfloat16`, else ``"float32"``; any other dtype as it is."""
    if dtype == "auto":
        return "bfloat16" if native_bfloat16() else "float32"
    return dtype


def update_precision(dtype: str) -> torch.autocast:
    """The autocast an update runs under: bfloat16 products (CPU autocast) when ``dtype`` is
    ``"bfloat16"`` (or ``"auto"`` on a CPU with :func:`native_bfloat16`), plain float32 (a
    disabled autocast) when it is ``"float32"``."""
    bf16 = resolve_update_dtype(dtype) == "bfloat16"
    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16)


@torch.no_grad()
def move_average(averaged: Iterable[torch.Tensor], trained: Iterable[torch.Tensor],
                 average: float) -> None:
    """A Polyak step: each averaged tensor moves ``1 - average`` of the way to its trained twin
    (an exponential average over about the last ``1 / (1 - average)`` steps)."""
    for a, t in zip(averaged, trained, strict=True):
        a.lerp_(t, 1.0 - average)


def check_finite(stats: Mapping[str, float], keys: Iterable[str], learner: str) -> None:
    """Raise ``FloatingPointError`` (naming ``learner`` and showing every stat) if one of
    ``keys`` in ``stats`` is NaN or infinite: training would go on from garbage weights."""
    if not all(math.isfinite(stats[key]) for key in keys):
        raise FloatingPointError(f"{learner} update produced non-finite values: {dict(stats)}")
