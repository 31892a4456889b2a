"""The learners a training run can use, by name (:attr:`TrainConfig.algo
<plaid.train.config.TrainConfig.algo>`): each name gives a factory that builds the
:class:`~plaid.algos.base.Algorithm` from the run's config and its networks, fresh or loaded.

    algo = make_algorithm(config, policy, value)
"""

from __future__ import annotations

from typing import Callable

from plaid.algos.base import Algorithm
from plaid.algos.distill import Distill
from plaid.algos.ppo import PPO
from plaid.train.checkpoint import resolve
from plaid.train.config import ALGO_ALIASES, TrainConfig
from plaid.train.loading import load_networks

Learner = Callable[[TrainConfig, object, object], Algorithm]
"""A learner's factory: ``(config, policy, value) -> Algorithm``."""


def _ppo(config: TrainConfig, policy, value) -> Algorithm:
    return PPO(policy, value, config.ppo, config.num_envs)


def _ptd(config: TrainConfig, policy, value) -> Algorithm:
    from plaid.algos.ptd import PTD

    return PTD(policy, value, config.ptd, config.num_envs)


def _distill(config: TrainConfig, policy, value) -> Algorithm:
    """The student (``policy``, ``value``) and every task's expert, each checked against the
    run's env (:func:`plaid.train.loading.load_networks`)."""
    experts, loaded = {}, {}
    for task in config.all_tasks:  # one copy of an expert that serves several tasks
        if task in config.routed_tasks:  # labelled by its pieces' experts
            continue
        path = resolve(config.experts[task])
        if path not in loaded:
            loaded[path] = load_networks(path, env=config.env)[:2]
        experts[task] = loaded[path]
    return Distill(policy, value, experts, config.env_tasks(), config.distill, config.num_envs,
                   routed=config.routed_tasks)


LEARNERS: dict[str, Learner] = {"ppo": _ppo, "ptd": _ptd, "distill": _distill}
"""Learner name -> its factory."""
ALIASES = ALGO_ALIASES
"""Other names of a learner (:data:`plaid.train.config.ALGO_ALIASES`)."""


def learner(name: str) -> Learner:
    """The factory of learner ``name`` (an alias gives its learner's)."""
    canonical = ALIASES.get(name, name)
    if canonical not in LEARNERS:
        raise ValueError(f"no learner {name!r}; the learners are "
                         f"{', '.join(sorted([*LEARNERS, *ALIASES]))}")
    return LEARNERS[canonical]


def make_algorithm(config: TrainConfig, policy, value) -> Algorithm:
    """The learner of ``config.algo``, built on ``policy`` and ``value``."""
    return learner(config.algo)(config, policy, value)
