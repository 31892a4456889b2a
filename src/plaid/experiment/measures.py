"""The numbers of an experiment's report: Tables 1 and 2, the task x stage matrix and the headline
summary, each over the seeds that have finished (the definitions: :mod:`plaid.experiment.report`).

    grid = load_grid("out/experiment")
    final_scores(grid, "plaid")      # {"flat": [0.91, 0.90], ..., "average": [...]}, over seeds
    summary(grid, "plaid")           # the headline numbers that `plaid run` prints
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from plaid.experiment.manifest import GridView, StageEntry
from plaid.experiment.paper import PAPER_LABELS

MISSING = "—"
"""What a table or figure shows where a number is missing (a stage not finished)."""
AVERAGE = "average"
"""The key of the average over the curriculum's tasks in :func:`final_scores` and
:func:`forgetting`."""

MEASURES = ("success", "score")
"""What a table or matrix can show: the locomotion measure, and the paper's."""


EPISODE_LISTS = {"score": "scores", "success": "successes", "distance": "distances",
                 "fall_rate": "falls"}
"""Where a stage's scoring keeps each measure per episode (episode ``k`` on the ``k``-th terrain
and start of the scoring seed, whatever the number of episodes)."""


def _on_task(result: dict[str, Any] | None, task: str) -> dict[str, Any]:
    """A finished stage's scoring on a task (empty where it has none)."""
    return (result or {}).get("scores", {}).get(task, {})


def _score(result: dict[str, Any] | None, task: str, measure: str = "score") -> float | None:
    """A finished stage's ``measure`` (score, success, distance, fall_rate) on a task, or None."""
    value = _on_task(result, task).get(measure)
    return None if value is None else float(value)


def _paired(final: dict[str, Any] | None, expert: dict[str, Any] | None, task: str,
            measure: str) -> tuple[float, float] | None:
    """The final policy's and the expert's ``measure`` on the terrains both were scored on: the
    first ``n`` episodes of each, ``n`` the fewer of their episodes (the final policy is scored
    on more terrains than an expert, and the first of them are the expert's). None where a
    result has no per-episode list."""
    lists = []
    for result in (final, expert):
        values = _on_task(result, task).get(EPISODE_LISTS[measure])
        if not values:
            return None
        lists.append(values)
    n = min(len(v) for v in lists)
    return float(np.mean(lists[0][:n], dtype=float)), float(np.mean(lists[1][:n], dtype=float))


def expert_stage(chain: list[StageEntry], task: str) -> StageEntry | None:
    """The first stage of the chain that learns ``task`` for the first time."""
    return next((s for s in chain if s.new_task == task), None)


def final_by_seed(grid: GridView, method: str, measure: str = "score"
                   ) -> dict[int, dict[str, float]]:
    """seed -> the final policy's ``measure`` on every task it was scored on (finished seeds
    only)."""
    by_seed = {}
    for seed in grid.seeds:
        result = grid.result(grid.chain(method, seed)[-1])
        if result is not None:
            by_seed[seed] = {t: s for t in result.get("scores", {})
                             if (s := _score(result, t, measure)) is not None}
    return by_seed


def forgetting_by_seed(grid: GridView, method: str, measure: str = "score"
                        ) -> dict[int, dict[str, float]]:
    """seed -> task -> the change of ``measure``, final against expert, where both have
    finished: relative, (final - expert) / expert (expert > 0), for the score; a difference,
    final - expert, for success. Paired: both on the same terrains, the expert's (the first
    episodes of the final policy's scoring; :func:`_paired`), so that the change is the
    policy's and not the terrains' (the first 10 incline terrains are 5 m easier than 30)."""
    by_seed = {}
    for seed in grid.seeds:
        chain = grid.chain(method, seed)
        final = grid.result(chain[-1])
        changes = {}
        for task in grid.tasks:
            expert = expert_stage(chain, task)
            if expert is None:
                continue
            learned = grid.result(expert)
            pair = _paired(final, learned, task, measure)
            new, old = pair if pair is not None else (
                _score(final, task, measure), _score(learned, task, measure))
            if new is None or old is None:
                continue
            if measure != "score":
                changes[task] = new - old
            elif old > 0:
                changes[task] = (new - old) / old
        by_seed[seed] = changes
    return by_seed


def task_columns(by_seed: dict[int, dict[str, float]], tasks: Sequence[str]
                 ) -> dict[str, list[float]]:
    """Per task, the values over seeds; and the per-seed average over the tasks, for the seeds
    that have every task."""
    columns = {t: [row[t] for row in by_seed.values() if t in row] for t in tasks}
    columns[AVERAGE] = [float(np.mean([row[t] for t in tasks])) for row in by_seed.values()
                        if tasks and all(t in row for t in tasks)]
    return columns


T_975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042)
"""Student's t at 0.975 for 1 to 30 degrees of freedom (1.96 beyond): the half-width of a 95 %
interval of a mean over n seeds is ``T_975[n - 2] * std / sqrt(n)``."""


def mean_interval(values: Sequence[float], low: float = -np.inf,
                  high: float = np.inf) -> tuple[float, float] | None:
    """The 95 % interval of the mean of ``values`` (seeds), by Student's t, within the range
    ``[low, high]`` the measure can take (a success's is [0, 1]); None for fewer than two
    values."""
    a = np.asarray(values, dtype=float)
    if a.size < 2:
        return None
    t = T_975[a.size - 2] if a.size - 1 <= len(T_975) else 1.96
    half = t * float(a.std(ddof=1)) / np.sqrt(a.size)
    return max(low, float(a.mean()) - half), min(high, float(a.mean()) + half)


def final_scores(grid: GridView, method: str) -> dict[str, list[float]]:
    """Table 2: each curriculum task's score of the method's final policy, one value per finished
    seed, and ``"average"``: each seed's mean over the tasks."""
    return task_columns(final_by_seed(grid, method), grid.tasks)


def forgetting(grid: GridView, method: str) -> dict[str, list[float]]:
    """Table 1: per curriculum task, (final - expert) / expert of its score, one value per seed
    where both have finished, and ``"average"``: each seed's mean over the tasks. Negative means
    forgotten."""
    return task_columns(forgetting_by_seed(grid, method), grid.tasks)


def matrix_values(grid: GridView, method: str, measure: str = "score"
                   ) -> tuple[list[StageEntry], np.ndarray]:
    """The longest of the method's chains and, per (seed, stage, eval task), the ``measure``
    (NaN where the stage has not finished)."""
    chains = [grid.chain(method, seed) for seed in grid.seeds]
    rows = max(chains, key=len)
    values = np.full((len(chains), len(rows), len(grid.eval_tasks)), np.nan)
    for k, chain in enumerate(chains):
        for i, stage in enumerate(chain):
            for j, task in enumerate(grid.eval_tasks):
                score = _score(grid.result(stage), task, measure)
                values[k, i, j] = np.nan if score is None else score
    return rows, values


def nanmean(values: np.ndarray, axis: int = 0) -> np.ndarray:
    """The mean over ``axis`` of the values that are not NaN; NaN where there are none."""
    count = np.sum(~np.isnan(values), axis=axis)
    total = np.nansum(values, axis=axis)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def matrix(grid: GridView, method: str, measure: str = "score"
           ) -> tuple[list[str], list[str], np.ndarray]:
    """The task x stage matrix: (stage names, eval tasks, the mean over seeds of each stage's
    policy's ``measure`` on each eval task, NaN where no seed has finished the stage)."""
    rows, values = matrix_values(grid, method, measure)
    return [s.name for s in rows], list(grid.eval_tasks), nanmean(values)


def _mean_or_none(values: Sequence[float]) -> float | None:
    return round(float(np.mean(values)), 4) if len(values) else None


def summary(grid: GridView, method: str = "plaid", seed: int | None = None) -> dict[str, Any]:
    """The headline numbers of a method (over its finished seeds, or one ``seed``), each per
    evaluation task (the curriculum's and the zero-shot ``mixed``), means over seeds:

    * ``success`` and ``success_average`` (over the curriculum's tasks), ``distance`` (m) and
      ``fall_rate`` of the final policy; ``success_change``: final - expert per task;
    * the paper's measure: ``scores`` and ``average``, ``forgetting`` (the relative change of
      the score, final against expert, with its ``average``) and ``mixed`` (the score there).

    None where missing."""
    if seed is not None and seed not in grid.seeds:
        raise ValueError(f"{grid.out}: no seed {seed} in the grid (it has {grid.seeds})")
    seeds = grid.seeds if seed is None else [seed]

    def finals(measure: str) -> dict[int, dict[str, float]]:
        return {s: v for s, v in final_by_seed(grid, method, measure).items() if s in seeds}

    def changes(measure: str) -> dict[str, float | None]:
        by_seed = {s: v for s, v in forgetting_by_seed(grid, method, measure).items()
                   if s in seeds}
        return {t: _mean_or_none(v) for t, v in task_columns(by_seed, grid.tasks).items()}

    def per_task(measure: str) -> dict[str, float | None]:
        by_seed = finals(measure)
        return {t: _mean_or_none([v[t] for v in by_seed.values() if t in v])
                for t in grid.eval_tasks}

    scores, success = finals("score"), finals("success")
    return {
        "method": method,
        "seeds": len(scores),
        "success": per_task("success"),
        "success_average": _mean_or_none(task_columns(success, grid.tasks)[AVERAGE]),
        "distance": per_task("distance"),
        "fall_rate": per_task("fall_rate"),
        "success_change": {t: v for t, v in changes("success").items() if t != AVERAGE},
        "scores": {t: _mean_or_none(task_columns(scores, grid.tasks)[t]) for t in grid.tasks},
        "average": _mean_or_none(task_columns(scores, grid.tasks)[AVERAGE]),
        "forgetting": changes("score"),
        "mixed": _mean_or_none([v["mixed"] for v in scores.values() if "mixed" in v]),
    }


def method_label(method: str) -> str:
    """The method's name with the paper's name for it, where the paper has one."""
    paper = PAPER_LABELS.get(method)
    return f"{method} ({paper})" if paper else method
