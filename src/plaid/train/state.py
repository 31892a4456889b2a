"""A training run's counters and records: what its checkpoints hold besides the weights, the
optimiser, the env and the random generators, so that a resumed run goes on counting where it
stopped."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from plaid.compat import upgrade_trainer_state
from plaid.train.config import TrainConfig

UNSAVED_EVAL_KEYS = ("trajectory", "profiles")
"""The keys of an evaluation's result that a checkpoint leaves out of ``last_eval``."""


@dataclass
class TrainerState:
    """Where a :class:`plaid.train.runner.Trainer` stands; a checkpoint's ``trainer`` section
    holds it (:meth:`to_dict`) beside the run's config."""

    steps: int = 0
    """Env steps so far (all envs together)."""
    updates: int = 0
    train_seconds: float = 0.0
    """Seconds of training (evaluation excluded)."""
    eval_seconds: float = 0.0
    next_eval: int | None = None
    """The step count at or after which the next training evaluation comes (None: only the
    evaluation at the end)."""
    next_checkpoint: int = 0
    """The step count at or after which the next ``latest`` checkpoint is written."""
    best_score: float = -math.inf
    best_success: float = -math.inf
    """The ``best`` checkpoint's evaluation (success, then score: ``plaid.train.selection``)."""
    recent_success: list[float] = field(default_factory=list)
    """The success of the last ``stop_patience`` training evaluations, oldest first."""
    evaluations: int = 0
    """Training evaluations done (the next one's index, for ``eval_terrains: fresh``)."""
    last_eval: dict | None = None
    """The latest training evaluation's result (a repeat of ``stop_rule: confirm`` aside)."""

    @classmethod
    def start(cls, config: TrainConfig) -> TrainerState:
        """The state of a new run of ``config``."""
        evaluating = config.eval_every and config.eval_episodes
        return cls(next_eval=config.eval_every if evaluating else None,
                   next_checkpoint=config.checkpoint_every)

    def to_dict(self) -> dict:
        """The checkpoint's form: plain data, ``last_eval`` without its trajectories."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if self.last_eval is not None:
            out["last_eval"] = {k: v for k, v in self.last_eval.items()
                                if k not in UNSAVED_EVAL_KEYS}
        return out

    @classmethod
    def from_dict(cls, data: dict, config: TrainConfig) -> TrainerState:
        """The state a checkpoint's ``trainer`` section holds, for a run of ``config``, as
        :func:`plaid.compat.upgrade_trainer_state` reads one that an older plaid wrote."""
        data = upgrade_trainer_state(data, config.stop_success, config.stop_patience)
        recent = [float(x) for x in data["recent_success"]]
        return cls(steps=int(data["steps"]), updates=int(data["updates"]),
                   train_seconds=float(data["train_seconds"]),
                   eval_seconds=float(data["eval_seconds"]), next_eval=data["next_eval"],
                   next_checkpoint=int(data["next_checkpoint"]),
                   best_score=float(data["best_score"]),
                   best_success=float(data["best_success"]), recent_success=recent,
                   evaluations=int(data["evaluations"]), last_eval=data["last_eval"])
