"""Which weights a run keeps and when it stops: the ``best`` checkpoint's rule (:func:`better`)
and the stopping rules of :class:`StopRule` (``TrainConfig.stop_success``, ``stop_patience``,
``stop_rule``), apart from the loop that evaluates."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from plaid.train.config import TrainConfig

TOLERANCE = 1e-9
"""Slack of a success compared with ``stop_success`` where it is a mean (pooled, confirm) or
the bar that asks for repeats (confirm): 0.9 of 10 episodes is the bar, whatever the rounding."""


def better(candidate: tuple[float, float], best: tuple[float, float]) -> bool:
    """Whether an evaluation's (success, score) beats the best so far: success first, the
    paper's score breaking ties. Standing still succeeds nowhere, so it never wins on score."""
    return candidate > best


@dataclass(frozen=True)
class StopRule:
    """When the last ``patience`` training evaluations say that a skill is learned: each of
    them reaches ``success`` (``streak``), or their mean does (``pooled``; for ``confirm`` they
    are one evaluation at the bar and its ``patience - 1`` repeats with the same weights).
    ``success`` 0: never (the run trains to its budget)."""

    success: float = 0.0
    patience: int = 2
    rule: str = "streak"

    @classmethod
    def of(cls, config: TrainConfig) -> StopRule:
        return cls(config.stop_success, config.stop_patience, config.stop_rule)

    def after(self, recent: Sequence[float], success: float) -> list[float]:
        """The successes the rule looks at after a training evaluation of ``success`` (not a
        repeat), given those before (``recent``, oldest first): the last ``patience``; for
        ``confirm`` this evaluation's alone, its repeats to be appended."""
        if self.rule != "confirm":
            return (list(recent) + [float(success)])[-self.patience:]
        return [float(success)]

    def repeats(self, success: float) -> int:
        """How many times an evaluation of ``success`` is repeated with the same weights, each
        on the next evaluation's terrains: ``patience - 1`` for ``confirm`` at the bar, else 0."""
        if self.rule == "confirm" and self.success and success >= self.success - TOLERANCE:
            return self.patience - 1
        return 0

    def learned(self, recent: Sequence[float]) -> bool:
        """Whether the successes ``recent`` (oldest first; :meth:`after`, with any repeats)
        say that the skill is learned."""
        if not self.success or len(recent) < self.patience:
            return False
        if self.rule in ("pooled", "confirm"):  # each has eval_episodes: the mean pools them
            return float(np.mean(recent)) >= self.success - TOLERANCE
        return min(recent) >= self.success
