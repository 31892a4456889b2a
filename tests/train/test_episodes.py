"""The per-update means of the training episodes (``plaid.train.episodes``), by hand."""

from __future__ import annotations

import math

import numpy as np

from plaid.task.reward import TERMS
from plaid.train.episodes import EpisodeStats


def info(n: int, fallen=(), ended=None) -> dict:
    out = {k: np.full(n, 0.5) for k in TERMS}
    out.update(fallen=np.isin(np.arange(n), fallen), stalled=np.zeros(n, bool),
               sunk=np.zeros(n, bool), level=np.full(n, 2.0), physics_error=np.zeros(n, bool))
    if ended is not None:
        done = np.isin(np.arange(n), list(ended))
        out.update(_ended_episode=done, ended_episode={
            "l": np.array([ended.get(i, (0, 0))[0] for i in range(n)], float),
            "r": np.array([ended.get(i, (0, 0))[1] for i in range(n)], float)})
    return out


def test_two_steps_of_two_envs_and_one_finished_episode():
    stats = EpisodeStats()
    stats.add(np.array([1.0, 0.0]), info(2))
    stats.add(np.array([0.5, 0.5]), info(2, fallen=[1], ended={1: (30, 12.0)}))
    row = stats.pop()
    assert row["reward"] == 0.5 and row["falls"] == 1 and row["level"] == 2.0
    assert row["episodes"] == 1 and (row["episode_length"], row["episode_return"]) == (30, 12.0)
    assert "hanging_soles" not in row
    empty = stats.pop()  # nothing since: means of nothing are 0, an episode's are NaN
    assert empty["reward"] == 0.0 and empty["episodes"] == 0
    assert math.isnan(empty["episode_length"]) and math.isnan(empty["episode_return"])
