"""The trainer's state as its checkpoints hold it (``plaid.train.state``)."""

from __future__ import annotations

import dataclasses
import math

from plaid.train.config import TrainConfig
from plaid.train.state import TrainerState

CONFIG = TrainConfig(eval_every=500, eval_episodes=5, checkpoint_every=300, stop_success=0.9,
                     stop_patience=3)
SAVED = {"steps": 1024, "updates": 8, "train_seconds": 12.5, "eval_seconds": 3.25,
         "next_eval": 1500, "next_checkpoint": 1200, "best_score": 0.5, "best_success": 0.8,
         "recent_success": [0.6, 0.8], "evaluations": 2,
         "last_eval": {"success": 0.8, "score": 0.5, "steps": 1000}}


def test_a_new_run_starts_at_zero_with_its_first_evaluation_and_checkpoint_ahead():
    state = TrainerState.start(CONFIG)
    assert (state.steps, state.updates, state.evaluations, state.recent_success) == (0, 0, 0, [])
    assert (state.next_eval, state.next_checkpoint) == (500, 300)
    assert state.best_score == state.best_success == -math.inf and state.last_eval is None
    for no_evals in ({"eval_every": 0}, {"eval_episodes": 0, "stop_success": 0.0}):
        assert TrainerState.start(dataclasses.replace(CONFIG, **no_evals)).next_eval is None


def test_the_checkpoint_form_has_the_fields_it_always_had_and_reads_back():
    state = TrainerState.from_dict(SAVED, CONFIG)
    assert state.to_dict() == SAVED
    assert list(state.to_dict()) == list(SAVED)  # the order of the keys, too
    traced = dataclasses.replace(state, last_eval={**SAVED["last_eval"], "trajectory": [1],
                                                   "profiles": [2]})
    assert traced.to_dict()["last_eval"] == SAVED["last_eval"]
    assert "trajectory" in traced.last_eval  # the trainer's own record keeps them


def test_a_checkpoint_written_before_the_window_and_the_count_reads_its_streak():
    old = {k: v for k, v in SAVED.items() if k not in ("recent_success", "evaluations")}
    state = TrainerState.from_dict({**old, "learned_streak": 2}, CONFIG)
    assert state.recent_success == [0.9, 0.9] and state.evaluations == 0
    long = TrainerState.from_dict({**old, "learned_streak": 7}, CONFIG)
    assert long.recent_success == [0.9] * 3  # at most stop_patience
    assert TrainerState.from_dict({**old, "learned_streak": 0}, CONFIG).recent_success == []
    assert TrainerState.from_dict({**SAVED, "last_eval": None}, CONFIG).last_eval is None
