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
from plaid.provenance import machine
from plaid.train.evaluate import Evaluator
from plaid.train.effective import LEARNER_SECTION, canonical_algo, resolved
from plaid.train.runner import TrainConfig, Trainer, load_policy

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


SCORING_FIELDS = ("seconds", "seed", "success_fraction", "checkpoint")
"""The fields of :class:`StageEval` that a score's numbers depend on, besides its episodes:
each task's score keeps them (``scoring``), and a score made with others is made again."""


def scoring_settings(evaluation: StageEval) -> dict[str, Any]:
    """What a score made under ``evaluation`` records of it (:data:`SCORING_FIELDS`)."""
    return {k: getattr(evaluation, k) for k in SCORING_FIELDS}


def missing_scores(result: dict, tasks, episodes: int = 1,
                   evaluation: StageEval | None = None) -> list[str]:
    """The tasks a finished stage's result has not been scored on (yet), or on fewer than
    ``episodes`` episodes, or without the locomotion measures (results of an older plaid), or,
    given ``evaluation``, with other scoring settings than its (:data:`SCORING_FIELDS`: an
    episode length, terrain seed, success fraction or checkpoint changed by ``--replace``, or
    a score of an older plaid that did not record them). A score on more episodes than asked
    is kept: a stage that is one chain's final policy and another's intermediate is scored
    on the final policy's episodes once, not again on fewer."""
    have = result["scores"]
    settings = None if evaluation is None else scoring_settings(evaluation)
    return [t for t in tasks if t not in have or "success" not in have[t]
            or have[t].get("episodes", 0) < episodes
            or (settings is not None and have[t].get("scoring") != settings)]


def job_missing_scores(job: StageJob, result: dict, evaluation: StageEval) -> list[str]:
    """:func:`missing_scores` of ``job``'s finished ``result`` under ``evaluation``: its
    tasks, on its episodes (:func:`scoring_episodes`), with its settings."""
    return missing_scores(result, job.eval_tasks, scoring_episodes(job, evaluation), evaluation)


def score_policy(stage_dir: Path, tasks, evaluation: StageEval, episodes: int | None = None,
                 num_threads: int = 0) -> dict[str, dict[str, Any]]:
    """Success, falls, distance, speed and the paper's score of a stage's policy on each task,
    on ``episodes`` (default ``evaluation.episodes``) terrains from ``evaluation.seed``."""
    return score_policies([(stage_dir, tasks, episodes)], evaluation, num_threads)[0][0]


def score_policies(stages, evaluation: StageEval, num_threads: int = 0
                   ) -> list[tuple[dict[str, dict[str, Any]], float]]:
    """:func:`score_policy` of several stages, ``(stage_dir, tasks, episodes)`` each, in as few
    passes as their envs allow: one when they are scored on the same env (every stage of a
    chain; the configs differ only in what training alone uses), each stage's episodes a block
    of its own acted on by its own policy, so that every number is the one its stage scored
    alone gives (``Evaluator.evaluate_blocks``). Returns each stage's (scores, minutes): the
    minutes are its pass's, shared among the pass's stages by the env seconds their episodes
    ran, so that they add up to the passes' wall clock."""
    groups: list[tuple[Any, list[int]]] = []  # (scoring env, the stages scored on it)
    policies, blocks = [], []
    for i, (stage_dir, tasks, episodes) in enumerate(stages):
        tasks = tuple(tasks)
        blocks.append([(t, episodes or evaluation.episodes) for t in tasks])
        if not tasks:  # a stage that is not scored (StageEval.intermediate)
            policies.append(None)
            continue
        act, train = load_policy(stage_dir, evaluation.checkpoint)
        policies.append(act)
        # what scoring uses of the env: the evaluation's env, terrains at their defaults
        env = dataclasses.replace(train.env_config.for_evaluation(), terrain=tasks[0],
                                  terrain_params={}, episode_seconds=evaluation.seconds)
        same = [g for g in groups if _same_scoring_env(g[0], env)]
        if same:
            same[0][1].append(i)
        else:
            groups.append((env, [i]))
    out: list[tuple[dict, float]] = [({}, 0.0) for _ in stages]
    for env, members in groups:
        start = time.perf_counter()
        pass_blocks = [b for i in members for b in blocks[i]]
        results = Evaluator(env, [t for t, _ in pass_blocks], [c for _, c in pass_blocks],
                            evaluation.seconds, evaluation.seed, num_threads,
                            evaluation.success_fraction).evaluate_blocks(
            [policies[i] for i in members for _ in blocks[i]])
        minutes = (time.perf_counter() - start) / 60.0
        env_seconds = [r["seconds"] * r["episodes"] for r in results]
        total = sum(env_seconds) or 1.0
        for i in members:
            mine, results = results[:len(blocks[i])], results[len(blocks[i]):]
            share, env_seconds = sum(env_seconds[:len(mine)]), env_seconds[len(mine):]
            out[i] = ({r["task"]: {**_kept(r), "scoring": scoring_settings(evaluation)}
                       for r in mine}, minutes * share / total)
    return out


def _same_scoring_env(a, b) -> bool:
    """Whether two stages are scored on the same env: their evaluation envs equal but for the
    ``terrain`` field, which (terrain parameters at their defaults) names the env's first task
    and nothing else."""
    return dataclasses.replace(a, terrain=b.terrain) == b


def _kept(result: dict) -> dict[str, Any]:
    """The numbers of an evaluation's result that a stage's result keeps (see SCORE_KEYS)."""
    kept = {k: round(float(result[k]), 6) for k in SCORE_KEYS}
    kept.update({k: result[k] for k in ("episodes", "success_ci", "fall_rate_ci", "scores",
                                        "successes", "falls", "distances")})
    return kept


def stage_threads(config: TrainConfig, torch_threads: int | None,
                  physics_threads: int | None) -> TrainConfig:
    """``config`` on a backend's share of the cores: the config's own thread counts, capped at
    the share (``physics_threads`` 0, all cores, becomes the share). The config's
    ``torch_threads`` is kept below the cap because PyTorch's products round by their thread
    count: an experiment computes the same numbers on any machine that gives a stage that
    many cores. None leaves a count as it is."""
    threads = {}
    if torch_threads is not None:
        threads["torch_threads"] = min(config.torch_threads, torch_threads)
    if physics_threads is not None:
        threads["physics_threads"] = physics_threads if config.physics_threads == 0 \
            else min(config.physics_threads, physics_threads)
    return dataclasses.replace(config, **threads) if threads else config


def run_stage(job: StageJob, evaluation: StageEval, progress: bool = True,
              torch_threads: int | None = None, physics_threads: int | None = None) -> dict:
    """Train ``job`` (or resume it), score it on ``job.eval_tasks`` and write its result. With
    ``evaluation.score_at: end`` the stage is not scored here: its result is written with the
    scores still missing, and the grid scores every such stage after its last one
    (:func:`score_stages`)."""
    done = read_result(job.dir)
    episodes = scoring_episodes(job, evaluation)
    later = evaluation.score_at == "end"
    if done is not None:
        if not later:  # the tasks it misses, if any (plaid add-skill)
            done = score_stages([job], evaluation, physics_threads or 0).get(job.dir, done)
        return done
    missing_inputs = [str(d) for d in job.depends if read_result(d) is None]
    if missing_inputs:
        raise RuntimeError(f"{job.label} needs the finished stage(s) {', '.join(missing_inputs)}")
    start = time.perf_counter()
    config = stage_threads(job.config, torch_threads, physics_threads)
    resume = (job.dir / "checkpoints" / "latest.pt").is_file()
    if not resume and job.dir.exists():
        shutil.rmtree(job.dir)
    summary = Trainer(config, job.dir, resume=resume).run(progress=progress,
                                                           stop_when=_fault_hook(job))
    train_done = time.perf_counter()
    scores = {} if later else score_policy(job.dir, job.eval_tasks, evaluation, episodes,
                                           config.physics_threads)
    stage = job.stage
    score_minutes = (time.perf_counter() - train_done) / 60.0
    result = {
        "stage": stage.name, "role": stage.role, "tasks": list(stage.tasks),
        "new_task": stage.new_task, "seed": job.seed, "key": job.key,
        "stopped": summary["stopped"],  # learned (the stopping rule fired) or budget
        "summary": summary, "scores": scores,
        "score_minutes": round(score_minutes, 3),
        # training + its evaluations (over every session, resumes included) + the scoring
        "total_minutes": round(summary["minutes"] + summary["eval_minutes"] + score_minutes, 3),
        # this session's share
        "wall_minutes": round((time.perf_counter() - start) / 60.0, 3),
        # trained over more than one session: its minutes are not one uninterrupted run's
        "resumed": resume,
        "provenance": {**machine(), "update_dtype": update_dtype(config)},
    }
    _write_result(job.dir, result)
    return result


def update_dtype(config: TrainConfig) -> str:
    """The dtype of ``config``'s updates: its learner's ``update_dtype`` (``auto`` resolved on
    this CPU); positive-TD updates in float32."""
    config = resolved(config)
    section = getattr(config, LEARNER_SECTION[canonical_algo(config.algo)])
    return getattr(section, "update_dtype", "float32")


def score_stages(jobs, evaluation: StageEval, num_threads: int = 0) -> dict[Path, dict]:
    """Score every finished stage of ``jobs`` that misses scores, all in one pass
    (:func:`score_policies`), and add them to its ``result.json`` (its ``score_minutes`` and
    ``total_minutes`` grow by its share of the pass); returns the updated results by stage
    directory."""
    todo = []
    for job in jobs:
        result = read_result(job.dir)
        if result is not None:
            missing = job_missing_scores(job, result, evaluation)
            if missing:
                todo.append((job, result, missing, scoring_episodes(job, evaluation)))
    scored = score_policies([(job.dir, missing, episodes) for job, _, missing, episodes in todo],
                            evaluation, num_threads)
    updated = {}
    for (job, result, _, _), (scores, minutes) in zip(todo, scored):
        result["scores"].update(scores)
        result["score_minutes"] = round(result.get("score_minutes", 0.0) + minutes, 3)
        if "total_minutes" in result:
            result["total_minutes"] = round(result["total_minutes"] + minutes, 3)
        _write_result(job.dir, result)
        updated[job.dir] = result
    return updated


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
    # strict JSON: a NaN or an infinity is a bug here, not a number for other tools to parse
    atomic_write_text(Path(stage_dir) / RESULT, json.dumps(result, indent=1, allow_nan=False)
                      + "\n")
