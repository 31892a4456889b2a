"""The report of an experiment directory: the paper's tables, a task x stage matrix and figures.

    grid = load_grid("out/experiment")
    final_scores(grid, "plaid")      # {"flat": [0.91, 0.90], ..., "average": [...]}, over seeds
    write_report("out/experiment")   # out/experiment/report/{report.md, report.html, img/*.png}

The directory is the one the experiment runner writes: ``grid.json`` (the curriculum's tasks, the
evaluation tasks, the methods, the seeds and each (method, seed)'s chain of stages) and
``stages/<dir>/`` per training run, with ``eval.csv`` while it trains and ``result.json`` once it
has finished (a stage dir may be shared by several methods' chains). A partly finished grid gives
a partial report: what is missing is shown as "—" and left out of every mean.

Definitions:

- **success**: the fraction of a policy's 100 s evaluation episodes that covered at least 80 %
  of the distance the target speed covers (80 m at 1 m/s) without falling; the measure of a
  skill. A stage's ``result.json`` holds it for every evaluation task, with the fall rate, the
  mean distance (m), the speed while upright and 95 % intervals.
- **score** (the paper's measure): a policy's mean reward per control step over 100 s
  evaluation episodes, in [0, 1] (0 after a fall), as in the paper (section 8.2). Imitating the
  clip on the spot earns most of it, so it never stands alone.
- **final policy** of a (method, seed): the last stage of its chain.
- **expert** for a task, per (method, seed): the first stage in the chain whose ``new_task`` is
  that task (the policy that learned it).
- **Table 2** (final score): the final policy's score on each curriculum task and the average
  over those tasks; mean ± sample standard deviation (ddof 1) over the seeds whose final stage
  has finished.
- **Table 1** (forgetting): per task, the relative change (final - expert) / expert of the
  task's score, and its average over tasks; mean ± std over seeds. Negative means forgotten,
  0 no change, -1 forgotten completely, as in the paper's Table 1. A seed counts for a task once
  both its final policy and that task's expert have finished.
- **success table**: the final policy's success per task (Table 2's twin), and the change of
  success, final - expert (Table 1's twin, a difference of fractions).
- **matrix**: per method, each stage of the chain (rows) scored on every evaluation task
  (columns, including the zero-shot ``mixed``), mean over the seeds where the stage finished;
  one matrix of success and one of the score.
- **Figure 2**: for each task after the first, the evaluation score on that task against env
  steps of the stage that learns it (``score`` of single-task stages, ``score_<task>`` of
  several-task ones) in each method, and, where the next stage distils it, that distillation
  (dashed) after it; mean ± std over seeds on a common step grid. Methods that share a stage are
  drawn once, with all their names.
- **Figure 3**: every distillation stage's ``score_<task>`` curves, mean ± std over seeds.
- **Figure 5**: the TL-Only chain's policy after each stage, scored on every task: forgetting.
- **Figure 7**: ``final_mixed.gif`` and ``final_mixed_strip.png`` from the report directory
  (rendered by the runner), embedded where present.
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from plaid.experiment.paper import (PAPER_LABELS, TABLE1_RELATIVE_CHANGE,  # noqa: E402
                                    TABLE2_FINAL_SCORE)
from plaid.viz.plots import read_csv  # noqa: E402
from plaid.train.checkpoint import atomic_write_text  # noqa: E402

MISSING = "—"
"""What a table shows where a number is missing (a stage not finished)."""
AVERAGE = "average"
"""The key of the average over the curriculum's tasks in :func:`final_scores` and
:func:`forgetting`."""
KINDS = ("rl", "tl", "multitask", "distill")
"""The kinds of stage: from scratch, transfer learning, one RL run over several tasks, DAgger."""
FIGURE7 = {"final_mixed.gif": "Figure 7: the final policy on mixed terrain (never trained on)",
           "final_mixed_strip.png": "Figure 7: still frames of the final policy on mixed terrain"}
"""The renders of the final policy on mixed terrain (in the report directory) that the report
embeds when present, and their captions."""
_MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


# --- the grid ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Stage:
    """One stage of a chain: a training run in ``OUT/<dir>``."""
    name: str
    kind: str
    tasks: tuple[str, ...]
    new_task: str | None
    dir: str


@dataclass
class Grid:
    """An experiment directory as read by :func:`load_grid`."""
    out: Path
    tasks: list[str]
    """The curriculum, in order."""
    eval_tasks: list[str]
    """The tasks every stage's policy is scored on (the curriculum's and zero-shot ones)."""
    methods: list[str]
    seeds: list[int]
    chains: dict[str, dict[int, list[Stage]]]
    """method -> seed -> its stages, in training order."""
    results: dict[str, dict[str, Any]]
    """stage dir -> its ``result.json``, for the stages that have finished."""

    def result(self, stage: Stage) -> dict[str, Any] | None:
        """The stage's ``result.json``, or None while it has not finished."""
        return self.results.get(stage.dir)

    def chain(self, method: str, seed: int) -> list[Stage]:
        """The (method, seed)'s stages; a clear error for a method the grid does not have."""
        if method not in self.chains:
            raise ValueError(f"{self.out}: no method {method!r} in the grid "
                             f"(it has {', '.join(self.methods)})")
        return self.chains[method][seed]


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: cannot read it as JSON: {e}") from e


def _require(mapping: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    """``mapping[key]``, which must be a ``kind``; else a ValueError that says where."""
    if not isinstance(mapping, dict) or key not in mapping:
        raise ValueError(f"{where}: missing {key!r}")
    if not isinstance(mapping[key], kind):
        names = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        raise ValueError(f"{where}: {key!r} must be a {names}, got {mapping[key]!r}")
    return mapping[key]


def _parse_stage(entry: Any, where: str) -> Stage:
    stage = Stage(name=_require(entry, "name", str, where),
                  kind=_require(entry, "kind", str, where),
                  tasks=tuple(_require(entry, "tasks", list, where)),
                  new_task=_require(entry, "new_task", (str, type(None)), where),
                  dir=_require(entry, "dir", str, where))
    if stage.kind not in KINDS:
        raise ValueError(f"{where}: unknown stage kind {stage.kind!r} (one of {', '.join(KINDS)})")
    return stage


def _parse_chains(raw: Any, methods: list[str], seeds: list[int], where: str
                  ) -> dict[str, dict[int, list[Stage]]]:
    chains: dict[str, dict[int, list[Stage]]] = {}
    for method in methods:
        per_seed = _require(raw, method, dict, f"{where} chains")
        chains[method] = {}
        for seed in seeds:
            entries = _require(per_seed, str(seed), list, f"{where} chains[{method!r}]")
            if not entries:
                raise ValueError(f"{where}: the chain of {method!r}, seed {seed} is empty")
            chains[method][seed] = [
                _parse_stage(e, f"{where} chains[{method!r}][{seed!r}][{i}]")
                for i, e in enumerate(entries)]
    return chains


def load_grid(out: str | os.PathLike) -> Grid:
    """Read ``OUT/grid.json`` and the ``result.json`` of every finished stage.

    A missing or malformed ``grid.json`` (or an unreadable ``result.json``) is a ValueError
    that names the file."""
    out = Path(out)
    path = out / "grid.json"
    if not path.is_file():
        raise ValueError(f"{path}: not found; is {out} an experiment directory?")
    raw = _read_json(path)
    where = str(path)
    lists = {key: _require(raw, key, list, where)
             for key in ("tasks", "eval_tasks", "methods", "seeds")}
    for key, values in lists.items():
        if not values:
            raise ValueError(f"{where}: {key!r} is empty")
    if not all(isinstance(s, int) and not isinstance(s, bool) for s in lists["seeds"]):
        raise ValueError(f"{where}: seeds must be integers, got {lists['seeds']!r}")
    chains = _parse_chains(_require(raw, "chains", dict, where), lists["methods"],
                           lists["seeds"], where)
    dirs = {s.dir for per_seed in chains.values() for chain in per_seed.values() for s in chain}
    results = {d: _read_json(out / d / "result.json") for d in sorted(dirs)
               if (out / d / "result.json").is_file()}
    return Grid(out=out, tasks=lists["tasks"], eval_tasks=lists["eval_tasks"],
                methods=lists["methods"], seeds=lists["seeds"], chains=chains, results=results)


# --- numbers -----------------------------------------------------------------------------------

MEASURES = ("success", "score")
"""What a table or matrix can show: the locomotion measure, and the paper's."""


def _score(result: dict[str, Any] | None, task: str, measure: str = "score") -> float | None:
    """A finished stage's ``measure`` (score, success, distance, fall_rate) on a task, or None."""
    if result is None:
        return None
    value = result.get("scores", {}).get(task, {}).get(measure)
    return None if value is None else float(value)


def _expert(chain: list[Stage], task: str) -> Stage | None:
    """The first stage of the chain that learns ``task`` for the first time."""
    return next((s for s in chain if s.new_task == task), None)


def _final_by_seed(grid: Grid, method: str, measure: str = "score"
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


def _forgetting_by_seed(grid: Grid, method: str, measure: str = "score"
                        ) -> dict[int, dict[str, float]]:
    """seed -> task -> the change of ``measure``, final against expert, where both have
    finished: relative, (final - expert) / expert (expert > 0), for the score; a difference,
    final - expert, for success."""
    by_seed = {}
    for seed in grid.seeds:
        chain = grid.chain(method, seed)
        final = grid.result(chain[-1])
        changes = {}
        for task in grid.tasks:
            expert = _expert(chain, task)
            new = _score(final, task, measure)
            old = _score(grid.result(expert), task, measure) if expert is not None else None
            if new is None or old is None:
                continue
            if measure != "score":
                changes[task] = new - old
            elif old > 0:
                changes[task] = (new - old) / old
        by_seed[seed] = changes
    return by_seed


def _columns(by_seed: dict[int, dict[str, float]], tasks: Sequence[str]) -> dict[str, list[float]]:
    """Per task, the values over seeds; and the per-seed average over the tasks, for the seeds
    that have every task."""
    columns = {t: [row[t] for row in by_seed.values() if t in row] for t in tasks}
    columns[AVERAGE] = [float(np.mean([row[t] for t in tasks])) for row in by_seed.values()
                        if tasks and all(t in row for t in tasks)]
    return columns


def final_scores(grid: Grid, method: str) -> dict[str, list[float]]:
    """Table 2: each curriculum task's score of the method's final policy, one value per finished
    seed, and ``"average"``: each seed's mean over the tasks."""
    return _columns(_final_by_seed(grid, method), grid.tasks)


def forgetting(grid: Grid, method: str) -> dict[str, list[float]]:
    """Table 1: per curriculum task, (final - expert) / expert of its score, one value per seed
    where both have finished, and ``"average"``: each seed's mean over the tasks. Negative means
    forgotten."""
    return _columns(_forgetting_by_seed(grid, method), grid.tasks)


def _matrix_values(grid: Grid, method: str, measure: str = "score"
                   ) -> tuple[list[Stage], np.ndarray]:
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


def _nanmean(values: np.ndarray, axis: int = 0) -> np.ndarray:
    """The mean over ``axis`` of the values that are not NaN; NaN where there are none."""
    count = np.sum(~np.isnan(values), axis=axis)
    total = np.nansum(values, axis=axis)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def matrix(grid: Grid, method: str, measure: str = "score"
           ) -> tuple[list[str], list[str], np.ndarray]:
    """The task x stage matrix: (stage names, eval tasks, the mean over seeds of each stage's
    policy's ``measure`` on each eval task, NaN where no seed has finished the stage)."""
    rows, values = _matrix_values(grid, method, measure)
    return [s.name for s in rows], list(grid.eval_tasks), _nanmean(values)


def _mean_or_none(values: Sequence[float]) -> float | None:
    return round(float(np.mean(values)), 4) if len(values) else None


def summary(grid: Grid, method: str = "plaid", seed: int | None = None) -> dict[str, Any]:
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
        return {s: v for s, v in _final_by_seed(grid, method, measure).items() if s in seeds}

    def changes(measure: str) -> dict[str, float | None]:
        by_seed = {s: v for s, v in _forgetting_by_seed(grid, method, measure).items()
                   if s in seeds}
        return {t: _mean_or_none(v) for t, v in _columns(by_seed, grid.tasks).items()}

    def per_task(measure: str) -> dict[str, float | None]:
        by_seed = finals(measure)
        return {t: _mean_or_none([v[t] for v in by_seed.values() if t in v])
                for t in grid.eval_tasks}

    scores, success = finals("score"), finals("success")
    return {
        "method": method,
        "seeds": len(scores),
        "success": per_task("success"),
        "success_average": _mean_or_none(_columns(success, grid.tasks)[AVERAGE]),
        "distance": per_task("distance"),
        "fall_rate": per_task("fall_rate"),
        "success_change": {t: v for t, v in changes("success").items() if t != AVERAGE},
        "scores": {t: _mean_or_none(_columns(scores, grid.tasks)[t]) for t in grid.tasks},
        "average": _mean_or_none(_columns(scores, grid.tasks)[AVERAGE]),
        "forgetting": changes("score"),
        "mixed": _mean_or_none([v["mixed"] for v in scores.values() if "mixed" in v]),
    }


# --- tables ------------------------------------------------------------------------------------

def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    """The mean and the sample standard deviation (NaN for fewer than two values)."""
    a = np.asarray(values, dtype=float)
    return float(a.mean()), (float(a.std(ddof=1)) if a.size > 1 else math.nan)


def _cell(values: Sequence[float], paper: float | None = None, seeds: int | None = None,
          signed: bool = False) -> str:
    """"0.712 ± 0.010 (paper 0.698)": the mean ± std over seeds ("—" without any), the paper's
    value, and "[n=1]" where fewer seeds than the row's ``seeds`` count."""
    fmt = "{:+.3f}" if signed else "{:.3f}"
    if len(values) == 0:
        text = MISSING
    else:
        mean, std = _mean_std(values)
        text = fmt.format(mean) + ("" if math.isnan(std) else f" ± {std:.3f}")
        if seeds is not None and len(values) < seeds:
            text += f" [n={len(values)}]"
    return text if paper is None else f"{text} (paper {fmt.format(paper)})"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _method_label(method: str) -> str:
    paper = PAPER_LABELS.get(method)
    return f"{method} ({paper})" if paper else method


def _seeds_cell(grid: Grid, finished: int) -> str:
    return f"{finished}/{len(grid.seeds)}"


def _table2(grid: Grid) -> list[str]:
    """Table 2, with a column per zero-shot eval task after the average."""
    zero_shot = [t for t in grid.eval_tasks if t not in grid.tasks]
    header = ["method", "seeds", *grid.tasks, AVERAGE, *(f"{t} (zero-shot)" for t in zero_shot)]
    rows = []
    for method in grid.methods:
        finals = _final_by_seed(grid, method)
        columns = _columns(finals, grid.tasks)
        paper = TABLE2_FINAL_SCORE.get(method, {})
        cells = [_cell(columns[t], paper.get(t), len(finals)) for t in [*grid.tasks, AVERAGE]]
        cells += [_cell([v[t] for v in finals.values() if t in v], None, len(finals))
                  for t in zero_shot]
        rows.append([_method_label(method), _seeds_cell(grid, len(finals)), *cells])
    return _table(header, rows)


def _table1(grid: Grid) -> list[str]:
    """Table 1; a row's seeds are those of its best-covered cell."""
    rows = []
    for method in grid.methods:
        by_seed = _forgetting_by_seed(grid, method)
        columns = _columns(by_seed, grid.tasks)
        seeds = max((len(v) for v in columns.values()), default=0)
        paper = TABLE1_RELATIVE_CHANGE.get(method, {})
        cells = [_cell(columns[t], paper.get(t), seeds, signed=True)
                 for t in [*grid.tasks, AVERAGE]]
        rows.append([_method_label(method), _seeds_cell(grid, seeds), *cells])
    return _table(["method", "seeds", *grid.tasks, AVERAGE], rows)


def _success_table(grid: Grid) -> list[str]:
    """Each method's final success per eval task and its average over the curriculum's tasks,
    then, per task, the change against the task's expert (final - expert)."""
    rows = []
    for method in grid.methods:
        finals = _final_by_seed(grid, method, "success")
        columns = _columns(finals, grid.tasks)
        cells = [_cell(columns[t], None, len(finals)) for t in [*grid.tasks, AVERAGE]]
        cells += [_cell([v[t] for v in finals.values() if t in v], None, len(finals))
                  for t in grid.eval_tasks if t not in grid.tasks]
        changes = _columns(_forgetting_by_seed(grid, method, "success"), grid.tasks)
        cells += [_cell(changes[t], None, len(finals), signed=True) for t in grid.tasks]
        rows.append([_method_label(method), _seeds_cell(grid, len(finals)), *cells])
    zero_shot = [t for t in grid.eval_tasks if t not in grid.tasks]
    header = ["method", "seeds", *grid.tasks, AVERAGE, *(f"{t} (zero-shot)" for t in zero_shot),
              *(f"change, {t}" for t in grid.tasks)]
    return _table(header, rows)


def _behaviour_table(grid: Grid) -> list[str]:
    """What each method's final policy does on each eval task: falls and distance walked in
    the evaluation episodes, mean over finished seeds. A score earned standing still (a high
    pose term, no progress) shows here as a short distance."""
    rows = []
    for method in grid.methods:
        results = [r for seed in grid.seeds
                   if (r := grid.result(grid.chain(method, seed)[-1])) is not None]
        cells = []
        for task in grid.eval_tasks:
            found = [r["scores"][task] for r in results if task in r.get("scores", {})]
            if not found:
                cells.append(MISSING)
                continue
            falls = float(np.mean([f.get("fall_rate", math.nan) for f in found]))
            metres = float(np.mean([f.get("distance", math.nan) for f in found]))
            text = f"{100 * falls:.0f}% falls, {metres:.1f} m"
            if len(found) == 1 and "success_ci" in found[0]:  # one seed: its 95 % intervals
                (s0, s1), (f0, f1) = found[0]["success_ci"], found[0]["fall_rate_ci"]
                text += (f", success {found[0]['success']:.2f} [{s0:.2f}, {s1:.2f}], falls "
                         f"[{100 * f0:.0f}, {100 * f1:.0f}]% ({found[0]['episodes']} episodes)")
            cells.append(text)
        rows.append([_method_label(method), *cells])
    return _table(["method", *grid.eval_tasks], rows)


def _matrix_table(grid: Grid, method: str, measure: str = "score") -> list[str]:
    """A method's matrix of ``measure`` as a table, with the seeds each stage has finished."""
    stages, values = _matrix_values(grid, method, measure)
    rows = []
    for i, stage in enumerate(stages):
        finished = int(np.any(~np.isnan(values[:, i, :]), axis=1).sum())
        cells = [_cell([v for v in values[:, i, j] if not np.isnan(v)], None, finished)
                 for j in range(len(grid.eval_tasks))]
        rows.append([f"`{stage.name}`", stage.kind, _seeds_cell(grid, finished), *cells])
    return _table(["stage", "kind", "seeds", *grid.eval_tasks], rows)


def _stage_uses(grid: Grid) -> dict[str, tuple[Stage, int, list[str]]]:
    """stage dir -> (the stage, its seed, the methods whose chains use it), in chain order."""
    uses: dict[str, tuple[Stage, int, list[str]]] = {}
    for method in grid.methods:
        for seed in grid.seeds:
            for stage in grid.chain(method, seed):
                uses.setdefault(stage.dir, (stage, seed, []))[2].append(method)
    return uses


def _last(path: Path, column: str) -> float | None:
    """The last number in a CSV column, or None."""
    if not path.is_file():
        return None
    values = [v for v in read_csv(path).get(column, []) if not math.isnan(v)]
    return values[-1] if values else None


def _number(value: float | None, fmt: str) -> str:
    return MISSING if value is None else fmt.format(value)


def _status_row(grid: Grid, stage: Stage, seed: int, methods: list[str]) -> list[str]:
    """A stage's row: finished (its result), started (its last logs) or pending."""
    run = grid.out / stage.dir
    result = grid.result(stage)
    if result is not None:
        info = result.get("summary", {})
        state, steps, minutes, score = ("finished", info.get("steps"), info.get("minutes"),
                                        info.get("score"))
    elif run.is_dir():
        progress = run / "progress.csv"
        state, steps, minutes, score = ("started", _last(progress, "steps"),
                                        _last(progress, "minutes"),
                                        _last(run / "eval.csv", "score"))
    else:
        state, steps, minutes, score = "pending", None, None, None
    return [f"`{stage.name}`", str(seed), ", ".join(methods), state, _number(steps, "{:,.0f}"),
            _number(minutes, "{:.1f}"), _number(score, "{:.3f}"), f"`{stage.dir}`"]


def _status(grid: Grid) -> list[str]:
    uses = _stage_uses(grid)
    rows = [_status_row(grid, stage, seed, methods) for stage, seed, methods in uses.values()]
    finished = sum(row[3] == "finished" for row in rows)
    lines = [f"{finished} of {len(rows)} stages finished "
             f"({sum(row[3] == 'started' for row in rows)} started, "
             f"{sum(row[3] == 'pending' for row in rows)} pending). The score is the "
             "stage's own (the mean over its tasks); a started stage shows its last evaluation.",
             ""]
    return lines + _table(["stage", "seed", "used by", "state", "env steps", "training minutes",
                           "score", "dir"], rows)


# --- figures -----------------------------------------------------------------------------------

Curve = tuple[np.ndarray, np.ndarray]
"""Env steps and a score at each evaluation."""


def _curve(grid: Grid, stage: Stage, column: str) -> Curve | None:
    """A column of the stage's ``eval.csv`` against env steps, or None where there is none."""
    path = grid.out / stage.dir / "eval.csv"
    if not path.is_file():
        return None
    columns = read_csv(path)
    if "steps" not in columns or column not in columns:
        return None
    x, y = np.asarray(columns["steps"]), np.asarray(columns[column])
    keep = ~(np.isnan(x) | np.isnan(y))
    return (x[keep], y[keep]) if keep.any() else None


def _score_column(stage: Stage, task: str) -> str:
    """The ``eval.csv`` column of a task's score: ``score`` for one task, else ``score_<task>``."""
    return "score" if len(stage.tasks) == 1 else f"score_{task}"


def _band(curves: Sequence[Curve], points: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The curves on a common step grid over all their steps: the mean and the sample std at each
    step over the curves that reach it (std NaN where fewer than two do)."""
    lo, hi = min(x[0] for x, _ in curves), max(x[-1] for x, _ in curves)
    xs = np.linspace(lo, hi, points) if hi > lo else np.array([lo])
    ys = np.stack([np.interp(xs, x, y, left=np.nan, right=np.nan) for x, y in curves])
    mean = _nanmean(ys)
    count = np.sum(~np.isnan(ys), axis=0)
    squares = np.nansum((ys - mean) ** 2, axis=0)
    std = np.where(count > 1, np.sqrt(squares / np.maximum(count - 1, 1)), np.nan)
    return xs, mean, std


def _draw(ax: plt.Axes, curves: Sequence[Curve], label: str, color: str, style: str = "-"
          ) -> None:
    xs, mean, std = _band(curves)
    ax.plot(xs, mean, style, color=color, label=label, marker="o" if xs.size == 1 else None)
    ax.fill_between(xs, mean - std, mean + std, color=color, alpha=0.2, lw=0)


def _method_color(grid: Grid, method: str) -> str:
    return f"C{grid.methods.index(method) % 10}"


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _plot_matrix(grid: Grid, path: Path) -> Path:
    """The task x stage matrices, success (left) and the paper's score (right), as annotated
    heatmaps, a row per method."""
    panels = [(method, measure, *matrix(grid, method, measure)) for method in grid.methods
              for measure in MEASURES]
    heights = [len(rows) + 1.5 for _, _, rows, _, _ in panels[::len(MEASURES)]]
    fig, axes = plt.subplots(len(grid.methods), len(MEASURES), squeeze=False,
                             figsize=(len(MEASURES) * (1.1 * len(grid.eval_tasks) + 2.5),
                                      0.4 * sum(heights) + 0.5),
                             gridspec_kw={"height_ratios": heights})
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.9")
    for ax, (method, measure, rows, cols, values) in zip(axes.ravel(), panels):
        ax.imshow(values, cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
        for (i, j), v in np.ndenumerate(values):
            ax.text(j, i, MISSING if np.isnan(v) else f"{v:.2f}", ha="center", va="center",
                    fontsize=8, color="black" if np.isnan(v) or v > 0.5 else "white")
        ax.set_xticks(range(len(cols)), cols, fontsize=8)
        ax.set_yticks(range(len(rows)), rows, fontsize=8)
        label = "success" if measure == "success" else "score (the paper's measure)"
        ax.set_title(f"{_method_label(method)}: {label}", fontsize=9)
    return _save(fig, path)


def _learning_pieces(chain: list[Stage], task: str) -> tuple[tuple[Stage, str], ...]:
    """The stage that learns ``task`` and, if the next one distils it, that one: (stage, the
    ``eval.csv`` column of the task's score)."""
    expert = _expert(chain, task)
    if expert is None:
        return ()
    pieces = [(expert, _score_column(expert, task))]
    after = chain[chain.index(expert) + 1:]
    if after and after[0].kind == "distill" and task in after[0].tasks:
        pieces.append((after[0], _score_column(after[0], task)))
    return tuple(pieces)


Track = tuple[tuple[int, tuple[tuple[Stage, str], ...]], ...]
"""Per seed, the pieces of a learning curve up to the one that the track draws."""


def _tracks(grid: Grid, task: str) -> dict[Track, list[str]]:
    """Figure 2's lines for a task: each track and the methods that share it."""
    tracks: dict[Track, list[str]] = {}
    for method in grid.methods:
        per_seed = {seed: _learning_pieces(grid.chain(method, seed), task) for seed in grid.seeds}
        for k in range(max(len(p) for p in per_seed.values())):
            track = tuple((seed, p[:k + 1]) for seed, p in per_seed.items() if len(p) > k)
            tracks.setdefault(track, []).append(method)
    return tracks


def _steps_done(grid: Grid, stage: Stage, column: str) -> float | None:
    """The env steps a stage trained for (its result, else its last evaluation)."""
    result = grid.result(stage)
    if result is not None and "steps" in result.get("summary", {}):
        return float(result["summary"]["steps"])
    curve = _curve(grid, stage, column)
    return None if curve is None else float(curve[0][-1])


def _track_curves(grid: Grid, track: Track) -> list[Curve]:
    """Each seed's curve of the track's last piece, shifted by the steps of the pieces before."""
    curves = []
    for _, pieces in track:
        before = [_steps_done(grid, *piece) for piece in pieces[:-1]]
        curve = _curve(grid, *pieces[-1])
        if curve is not None and None not in before:
            curves.append((curve[0] + sum(before), curve[1]))
    return curves


def _plot_figure2(grid: Grid, path: Path) -> Path | None:
    """Figure 2: learning each new task, per method."""
    tasks = grid.tasks[1:]
    panels = {task: [(track, methods, curves) for track, methods in _tracks(grid, task).items()
                     if (curves := _track_curves(grid, track))] for task in tasks}
    if not any(panels.values()):
        return None
    fig, axes = plt.subplots(1, len(tasks), squeeze=False, figsize=(4.2 * len(tasks), 3.6))
    for ax, task in zip(axes[0], tasks):
        for track, methods, curves in panels[task]:
            stage, _ = track[0][1][-1]
            _draw(ax, curves, f"{', '.join(methods)}: {stage.name}",
                  _method_color(grid, methods[0]), "-" if len(track[0][1]) == 1 else "--")
        ax.set(title=f"learning {task}", xlabel="env steps", ylabel=f"score on {task}",
               ylim=(0, 1))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def _distill_stages(grid: Grid) -> dict[tuple[tuple[int, Stage], ...], list[str]]:
    """Every distillation stage (per seed) and the methods whose chains have it."""
    stages: dict[tuple[tuple[int, Stage], ...], list[str]] = {}
    for method in grid.methods:
        chains = {seed: grid.chain(method, seed) for seed in grid.seeds}
        for i in range(max(len(c) for c in chains.values())):
            key = tuple((seed, c[i]) for seed, c in chains.items()
                        if len(c) > i and c[i].kind == "distill")
            if key:
                stages.setdefault(key, []).append(method)
    return stages


def _plot_figure3(grid: Grid, path: Path) -> Path | None:
    """Figure 3: each distillation stage's score on each of its tasks."""
    panels = []
    for key, methods in _distill_stages(grid).items():
        stage = key[0][1]
        lines = {task: curves for task in stage.tasks
                 if (curves := [c for _, s in key
                                if (c := _curve(grid, s, _score_column(s, task))) is not None])}
        if lines:
            panels.append((f"{', '.join(methods)}: {stage.name}", lines))
    if not panels:
        return None
    ncols = min(3, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = plt.subplots(nrows, ncols, squeeze=False, figsize=(4.2 * ncols, 3.4 * nrows))
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    for ax, (title, lines) in zip(axes.flat, panels):
        for task, curves in lines.items():
            _draw(ax, curves, task, f"C{grid.eval_tasks.index(task) % 10}"
                  if task in grid.eval_tasks else "k")
        ax.set(title=title, xlabel="env steps", ylabel="score", ylim=(0, 1))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def _plot_figure5(grid: Grid, path: Path, method: str = "tl-only") -> Path | None:
    """Figure 5: the TL-Only policy after each of its stages, scored on every task."""
    if method not in grid.methods:
        return None
    rows, cols, values = matrix(grid, method)
    if np.isnan(values).all():
        return None
    fig, ax = plt.subplots(figsize=(1.2 * len(rows) + 3.5, 3.6))
    for j, task in enumerate(cols):
        ax.plot(range(len(rows)), values[:, j], "-" if task in grid.tasks else "--", marker="o",
                color=f"C{j % 10}", label=task)
    ax.set_xticks(range(len(rows)), rows, fontsize=8)
    ax.set(title=f"{_method_label(method)}: the policy after each stage", xlabel="stage",
           ylabel="score", ylim=(0, 1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, title="scored on", title_fontsize=7, loc="center left",
              bbox_to_anchor=(1.0, 0.5))
    return _save(fig, path)


# --- the report --------------------------------------------------------------------------------

def _definitions() -> list[str]:
    """The definitions of this module's docstring as Markdown bullets (one source for both)."""
    text = (__doc__ or "").partition("Definitions:")[2]
    bullets: list[str] = []
    for line in text.strip().splitlines():
        if line.startswith("- "):
            bullets.append(line)
        elif bullets:
            bullets[-1] += " " + line.strip()
    return [b.replace("``", "`") for b in bullets]


def _image(caption: str, path: Path | None, report_dir: Path, absent: str = "") -> list[str]:
    """An image's Markdown line (its path relative to the report), or ``absent`` without one."""
    if path is None:
        return [f"{caption}: {absent}", ""]
    return [f"![{caption}]({os.path.relpath(path.resolve(), report_dir.resolve())})", ""]


def _markdown(grid: Grid, report_dir: Path, figures: dict[str, Path | None],
              renders: dict[str, Path]) -> str:
    zero_shot = ", ".join(t for t in grid.eval_tasks if t not in grid.tasks) or "nothing else"
    lines = [
        "# PLAiD reproduction: experiment report", "",
        f"Experiment `{grid.out}`: curriculum {' → '.join(grid.tasks)}; every policy is also "
        f"scored on {zero_shot} (never trained on); methods {', '.join(grid.methods)}; seeds "
        f"{', '.join(map(str, grid.seeds))}.", "",
        "## Definitions", "", *_definitions(), "",
        "Cells are mean ± std over seeds (no ± with one seed), `[n=k]` where a cell has fewer "
        f"seeds than its row, and the paper's value in parentheses; {MISSING} is not finished.",
        "",
        "## Status", "", *_status(grid), "",
        "## Success: does the final policy cross each terrain?", "",
        "The fraction of evaluation episodes that covered 80 % of the target distance without "
        "falling, then the change against each task's expert (final - expert).", "",
        *_success_table(grid), "",
        "## Table 2: the final policy's score (the paper's measure)", "", *_table2(grid), "",
        "## Table 1: relative change of each task's score, final vs expert (forgetting)", "",
        *_table1(grid), "",
        "## What the final policy does", "",
        "Falls and distance walked per evaluation episode (the target speed, 1 m/s, covers "
        "about 100 m in an episode), mean over seeds.", "",
        *_behaviour_table(grid), "",
        "## The task x stage matrix", "",
        "Each stage's policy on every evaluation task, mean over the seeds where it "
        "finished: success, then the paper's score.", "",
    ]
    for method in grid.methods:
        lines += [f"### {_method_label(method)}: success", "",
                  *_matrix_table(grid, method, "success"), "",
                  f"### {_method_label(method)}: score", "", *_matrix_table(grid, method), ""]
    lines += _image("The task x stage matrix", figures["matrix"], report_dir)
    lines += ["## Figure 2: learning each new task", ""]
    lines += _image("Figure 2: score on the new task vs env steps, mean ± std over seeds "
                    "(dashed: the distillation after it)", figures["figure2"], report_dir,
                    "no evaluations yet of a stage that learns a task after the first.")
    lines += ["## Figure 3: distillation", ""]
    lines += _image("Figure 3: each distillation stage's score on each of its tasks",
                    figures["figure3"], report_dir, "no distillation evaluations yet.")
    lines += ["## Figure 5: TL-Only forgets", ""]
    lines += _image("Figure 5: the TL-Only policy after each stage, scored on every task",
                    figures["figure5"], report_dir,
                    "no finished stage of a `tl-only` method.")
    lines += ["## Figure 7: the final policy on mixed terrain", ""]
    if not renders:
        lines += [f"Not rendered yet (the runner writes {' and '.join(f'`{n}`' for n in FIGURE7)}"
                  " into the report directory).", ""]
    for caption, path in renders.items():
        lines += _image(caption, path, report_dir)
    return "\n".join(lines)


def _inline(text: str) -> str:
    """Escaped text with `code` and **bold**."""
    text = html.escape(text, quote=False)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", text)


def _data_uri(path: Path) -> str:
    """The image as a ``data:`` URI."""
    mime = _MIME[path.suffix.lower()]
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _cells(line: str, tag: str) -> str:
    cells = line.strip().strip("|").split("|")
    return "<tr>" + "".join(f"<{tag}>{_inline(c.strip())}</{tag}>" for c in cells) + "</tr>"


def _blocks(lines: list[str]) -> list[list[str]]:
    """The non-blank lines in blocks: a table's adjacent rows or a list's adjacent bullets
    together, any other line alone."""
    blocks: list[list[str]] = []
    previous = ""
    for line in lines:
        marker = next((m for m in ("|", "- ") if line.startswith(m)), None)
        if marker and previous.startswith(marker):
            blocks[-1].append(line)
        elif line.strip():
            blocks.append([line])
        previous = line
    return blocks


_IMAGE = re.compile(r"!\[(.*)\]\((.+)\)")
_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1, h2, h3 { line-height: 1.2; } h2 { border-bottom: 1px solid #ddd; padding-bottom: .2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; }
th { background: #f3f3f3; } tr:nth-child(even) td { background: #fafafa; }
code { background: #f3f3f3; padding: 0 .2em; border-radius: 3px; font-size: 0.95em; }
figure { margin: 1em 0; } img { max-width: 100%; } figcaption { color: #555; font-size: .9em; }
"""


def _html(markdown: str, report_dir: Path) -> str:
    """The report's Markdown (headings, paragraphs, bullets, tables, images on their own line)
    as one self-contained HTML page: images embedded as data URIs, no external references."""
    body: list[str] = []
    lines = markdown.splitlines()
    for block in _blocks(lines):
        line = block[0]
        if heading := re.match(r"(#{1,6}) (.*)", line):
            n = len(heading[1])
            body.append(f"<h{n}>{_inline(heading[2])}</h{n}>")
        elif image := _IMAGE.fullmatch(line):
            body.append(f'<figure><img alt="{html.escape(image[1])}" '
                        f'src="{_data_uri(report_dir / image[2])}">'
                        f"<figcaption>{_inline(image[1])}</figcaption></figure>")
        elif line.startswith("|"):
            rows = [_cells(block[0], "th")] + [_cells(r, "td") for r in block[2:]]
            body.append("<table>" + "".join(rows) + "</table>")
        elif line.startswith("- "):
            body.append("<ul>" + "".join(f"<li>{_inline(b[2:])}</li>" for b in block) + "</ul>")
        else:
            body.append(f"<p>{_inline(line)}</p>")
    title = html.escape(lines[0].lstrip("# ")) if lines else "report"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{title}</title>'
            f"<style>{_CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def _embeddable(path: Path, caption: str) -> Path:
    """The path of an image that the HTML can embed; else a ValueError that names it."""
    if not path.is_file():
        raise ValueError(f"{path}: no such image (given for {caption!r})")
    if path.suffix.lower() not in _MIME:
        raise ValueError(f"{path}: cannot embed a {path.suffix or 'suffix-less'} file "
                         f"(one of {', '.join(_MIME)})")
    return path


def write_report(out: str | os.PathLike, report_dir: str | os.PathLike | None = None,
                 extra_images: dict[str, Path] | None = None) -> Path:
    """Write ``report.md``, ``report.html`` (self-contained) and ``img/*.png`` for the
    experiment in ``out``, into ``report_dir`` (default ``out/report``); a partly finished
    experiment gives a partial report. Figure 7 embeds ``final_mixed.gif`` and
    ``final_mixed_strip.png`` from ``report_dir`` where present, and ``extra_images``
    (caption -> image path; PNG, GIF or JPEG) after them, each file once. Returns the path of
    ``report.md``."""
    grid = load_grid(out)
    report_dir = Path(report_dir) if report_dir is not None else grid.out / "report"
    img = report_dir / "img"
    img.mkdir(parents=True, exist_ok=True)
    renders = {caption: report_dir / name for name, caption in FIGURE7.items()
               if (report_dir / name).is_file()}
    shown = {p.resolve() for p in renders.values()}
    for caption, path in (extra_images or {}).items():
        if _embeddable(Path(path), caption).resolve() not in shown:
            renders[caption] = Path(path)
    figures = {"matrix": _plot_matrix(grid, img / "matrix.png"),
               "figure2": _plot_figure2(grid, img / "figure2_learning.png"),
               "figure3": _plot_figure3(grid, img / "figure3_distillation.png"),
               "figure5": _plot_figure5(grid, img / "figure5_tl_only.png")}
    markdown = _markdown(grid, report_dir, figures, renders)
    atomic_write_text(report_dir / "report.md", markdown + "\n")
    atomic_write_text(report_dir / "report.html", _html(markdown, report_dir))
    return report_dir / "report.md"
