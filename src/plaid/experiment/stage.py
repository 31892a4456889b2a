"""Running one stage: train (or resume), then score its policy on every task.

A stage directory is a training run (``config.yaml``, logs, ``checkpoints/``) plus
``result.json``, written atomically when the stage has finished and been scored. So:

* ``result.json`` present: the stage is done and is never recomputed; if the experiment has
  gained tasks since (``plaid add-skill``), only the missing tasks are scored and added.
* a ``checkpoints/latest.pt`` without ``result.json``: the stage stopped part-way and resumes
  from that checkpoint, exactly (the trainer's resume is bit-exact); a stage killed while being
  scored resumes a finished training, which trains no further, and is scored again.
* anything else (killed before its first checkpoint): the partial directory is cleared and the
  stage starts again.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

from plaid.experiment.config import StageEval
from plaid.experiment.plan import StageJob
from plaid.io import atomic_write_text
from plaid.train.evaluate import Evaluator
from plaid.train.runner import Trainer, load_policy

RESULT = "result.json"
SCORE_KEYS = ("success", "fall_rate", "distance", "speed", "score", "score_std", "seconds")
"""The numbers kept per task (rounded); ``success_ci``, ``fall_rate_ci``, ``episodes`` and the
per-episode ``scores``, ``successes`` and ``distances`` are kept too."""


def read_result(stage_dir: Path) -> dict | None:
    path = Path(stage_dir) / RESULT
    return json.loads(path.read_text()) if path.is_file() else None


def scoring_episodes(job: StageJob, evaluation: StageEval) -> int:
    """Episodes per task a stage's policy is scored on: more for a chain's final policy."""
    return evaluation.final_episodes if job.final else evaluation.episodes


def missing_scores(result: dict, tasks, episodes: int = 1) -> list[str]:
    """The tasks a finished stage's result has not been scored on (yet), or on fewer than
    ``episodes`` episodes, or without the locomotion measures (results of an older plaid)."""
    have = result["scores"]
    return [t for t in tasks if t not in have or "success" not in have[t]
            or have[t].get("episodes", 0) < episodes]


def score_policy(stage_dir: Path, tasks, evaluation: StageEval, episodes: int | None = None,
                 num_threads: int = 0) -> dict[str, dict[str, Any]]:
    """Success, falls, distance, speed and the paper's score of a stage's policy on each task,
    on ``episodes`` (default ``evaluation.episodes``) terrains from ``evaluation.seed``."""
    if not tasks:  # a stage that is not scored (StageEval.intermediate)
        return {}
    act, train = load_policy(stage_dir, evaluation.checkpoint)
    env_config = dataclasses.replace(train.env_config, terrain_params={})
    episodes = episodes or evaluation.episodes
    scores = {}
    results = Evaluator(env_config, tuple(tasks), episodes, evaluation.seconds, evaluation.seed,
                        num_threads, evaluation.success_fraction).evaluate(act)
    for task, result in results.items():  # every task in one pass, as task by task
        scores[task] = {k: round(float(result[k]), 6) for k in SCORE_KEYS}
        scores[task].update({k: result[k] for k in ("episodes", "success_ci", "fall_rate_ci",
                                                     "scores", "successes", "falls", "distances")})
    return scores


def run_stage(job: StageJob, evaluation: StageEval, progress: bool = True,
              torch_threads: int | None = None, physics_threads: int | None = None) -> dict:
    """Train ``job`` (or resume it), score it on ``job.eval_tasks`` and write its result."""
    done = read_result(job.dir)
    episodes = scoring_episodes(job, evaluation)
    if done is not None:
        missing = missing_scores(done, job.eval_tasks, episodes)
        if missing:
            done["scores"].update(score_policy(job.dir, missing, evaluation, episodes,
                                               physics_threads or 0))
            _write_result(job.dir, done)
        return done
    missing_inputs = [str(d) for d in job.depends if read_result(d) is None]
    if missing_inputs:
        raise RuntimeError(f"{job.label} needs the finished stage(s) {', '.join(missing_inputs)}")
    start = time.perf_counter()
    config = job.config
    threads = {k: v for k, v in (("torch_threads", torch_threads),
                                 ("physics_threads", physics_threads)) if v is not None}
    if threads:
        config = dataclasses.replace(config, **threads)
    resume = (job.dir / "checkpoints" / "latest.pt").is_file()
    if not resume and job.dir.exists():
        shutil.rmtree(job.dir)
    summary = Trainer(config, job.dir, resume=resume).run(progress=progress,
                                                           stop_when=_fault_hook(job))
    train_done = time.perf_counter()
    scores = score_policy(job.dir, job.eval_tasks, evaluation, episodes, config.physics_threads)
    stage = job.stage
    score_minutes = (time.perf_counter() - train_done) / 60.0
    result = {
        "stage": stage.name, "kind": stage.kind, "tasks": list(stage.tasks),
        "new_task": stage.new_task, "seed": job.seed, "key": job.key,
        "stopped": summary["stopped"],  # learned (the stopping rule fired) or budget
        "summary": summary, "scores": scores,
        "score_minutes": round(score_minutes, 3),
        # training + its evaluations (over every session, resumes included) + the scoring
        "total_minutes": round(summary["minutes"] + summary["eval_minutes"] + score_minutes, 3),
        # this session's share
        "wall_minutes": round((time.perf_counter() - start) / 60.0, 3),
    }
    _write_result(job.dir, result)
    return result


def _fault_hook(job: StageJob):
    """For tests of fault tolerance: ``PLAID_FAULT_EXIT=<stage name>:<marker file>`` ends this
    process once, in the middle of that stage (at an evaluation, with a checkpoint on disk),
    the way a killed worker ends; the marker file records that it happened."""
    name, _, marker = os.environ.get("PLAID_FAULT_EXIT", "").partition(":")
    if name != job.stage.name or not marker:
        return None

    def stop_when(_result) -> bool:
        if not os.path.exists(marker) and (job.dir / "checkpoints" / "latest.pt").is_file():
            Path(marker).touch()
            os._exit(17)
        return False

    return stop_when


def _write_result(stage_dir: Path, result: dict) -> None:
    atomic_write_text(Path(stage_dir) / RESULT, json.dumps(result, indent=1) + "\n")
