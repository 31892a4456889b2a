"""A small hand-written experiment directory for the report's tests: ``grid.json`` and the stages'
``eval.csv`` and ``result.json``, as the experiment runner writes them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

TASKS = ["flat", "incline"]
EVAL_TASKS = ["flat", "incline", "mixed"]

# Each finished stage's policy scored on flat, incline and mixed, per seed.
SCORES = {
    "rl_flat": {0: (0.90, 0.30, 0.20), 1: (0.80, 0.20, 0.10)},
    "tl_incline": {0: (0.60, 0.70, 0.40), 1: (0.40, 0.60, 0.30)},
    "distill_incline": {0: (0.99, 0.77, 0.50), 1: (0.88, 0.54, 0.40)},
    "multi_incline": {0: (0.85, 0.50, 0.30)},  # seed 1 has started, not finished
}
STAGES = {  # name -> (kind, tasks, new_task)
    "rl_flat": ("rl", ["flat"], "flat"),
    "tl_incline": ("tl", ["incline"], "incline"),
    "distill_incline": ("distill", ["flat", "incline"], None),
    "multi_incline": ("multitask", ["flat", "incline"], "incline"),
    "rl_incline": ("rl", ["incline"], "incline"),  # never started
}
CHAINS = {
    "plaid": ["rl_flat", "tl_incline", "distill_incline"],
    "tl-only": ["rl_flat", "tl_incline"],
    "multitasker": ["rl_flat", "multi_incline"],
    "parallel": ["rl_flat", "rl_incline"],
}


def stage_dir(name: str, seed: int) -> str:
    return f"stages/{name}-s{seed}-0123456789"


def _entry(name: str, seed: int) -> dict:
    role, tasks, new_task = STAGES[name]
    return {"name": name, "role": role, "tasks": tasks, "new_task": new_task,
            "dir": stage_dir(name, seed)}


def _write_eval(run: Path, name: str, seed: int) -> None:
    """Three evaluations at 0, 1000 and 2000 steps: the seed's score times 0, 0.5 and 1."""
    _, tasks, _ = STAGES[name]
    final = dict(zip(EVAL_TASKS, SCORES[name].get(seed, (0.5, 0.5, 0.5))))
    columns = ["steps", "minutes", "score", "fall_rate"] + (
        [f"score_{t}" for t in tasks] if len(tasks) > 1 else [])
    lines = [",".join(columns)]
    for frac, steps in ((0.0, 0), (0.5, 1000), (1.0, 2000)):
        per_task = [frac * final[t] for t in tasks]
        row = [steps, steps / 1000, float(np.mean(per_task)), 0.0] + (
            per_task if len(tasks) > 1 else [])
        lines.append(",".join(str(v) for v in row))
    (run / "eval.csv").write_text("\n".join(lines) + "\n")
    (run / "progress.csv").write_text("steps,minutes,reward\n1000,1.0,0.4\n2000,2.0,0.5\n")


def _write_result(run: Path, name: str, seed: int) -> None:
    role, tasks, new_task = STAGES[name]
    # success in the fixture: 1 where the score is at least 0.6, else 0.2
    scores = {t: {"score": s, "score_std": 0.01, "fall_rate": 0.0, "distance": 100 * s,
                  "speed": s, "success": 1.0 if s >= 0.6 else 0.2}
              for t, s in zip(EVAL_TASKS, SCORES[name][seed])}
    own = float(np.mean([scores[t]["score"] for t in tasks]))
    result = {"stage": name, "role": role, "tasks": tasks, "new_task": new_task, "seed": seed,
              "summary": {"steps": 2000, "minutes": 2.0, "eval_minutes": 0.1, "score": own},
              "scores": scores, "wall_minutes": 2.2}
    (run / "result.json").write_text(json.dumps(result))


@pytest.fixture
def out(tmp_path: Path) -> Path:
    """A two-task, two-seed experiment: everything finished but the MultiTasker's seed 1 (started)
    and the Parallel baseline's rl_incline (not started)."""
    seeds = [0, 1]
    grid = {"tasks": TASKS, "eval_tasks": EVAL_TASKS, "methods": list(CHAINS), "seeds": seeds,
            "chains": {m: {str(s): [_entry(n, s) for n in chain] for s in seeds}
                       for m, chain in CHAINS.items()}}
    (tmp_path / "grid.json").write_text(json.dumps(grid))
    for name, per_seed in SCORES.items():
        for seed in seeds:
            run = tmp_path / stage_dir(name, seed)
            run.mkdir(parents=True)
            _write_eval(run, name, seed)
            if seed in per_seed:
                _write_result(run, name, seed)
    return tmp_path
