"""The report's Markdown tables, each a list of lines: the paper's Table 2 and Table 1, the
success table, what the final policy does, seed by seed, a method's task x stage matrix and the
status of every stage. :mod:`~plaid.experiment.report` assembles them into the page, and its docstring defines
what each measures.

A cell is the mean ± sample standard deviation over seeds, ``[n=k]`` where it has fewer seeds
than its row, and the paper's value in parentheses; a missing one is ``MISSING``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from plaid.experiment.manifest import GridView, StageEntry
from plaid.experiment.measures import (AVERAGE, MISSING, final_by_seed, forgetting_by_seed,
                                       matrix_values, mean_interval, method_label,
                                       task_columns)
from plaid.experiment.paper import PAPER_CURRICULUM, TABLE1_RELATIVE_CHANGE, TABLE2_FINAL_SCORE
from plaid.viz.plots import read_csv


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


def _seeds_cell(grid: GridView, finished: int) -> str:
    return f"{finished}/{len(grid.seeds)}"


def _paper_row(grid: GridView, table: dict[str, dict[str, float]], method: str) -> dict:
    """The paper's numbers for ``method``'s row, where the curriculum is the paper's (the
    same tasks in the same order); none for another, whose final policy learned other
    skills."""
    return table.get(method, {}) if tuple(grid.tasks) == PAPER_CURRICULUM else {}


def table2(grid: GridView) -> list[str]:
    """Table 2, with a column per zero-shot eval task after the average."""
    zero_shot = [t for t in grid.eval_tasks if t not in grid.tasks]
    header = ["method", "seeds", *grid.tasks, AVERAGE, *zero_shot]
    rows = []
    for method in grid.methods:
        finals = final_by_seed(grid, method)
        columns = task_columns(finals, grid.tasks)
        paper = _paper_row(grid, TABLE2_FINAL_SCORE, method)
        cells = [_cell(columns[t], paper.get(t), len(finals)) for t in [*grid.tasks, AVERAGE]]
        cells += [_cell([v[t] for v in finals.values() if t in v], None, len(finals))
                  for t in zero_shot]
        rows.append([method_label(method), _seeds_cell(grid, len(finals)), *cells])
    return _table(header, rows)


def table1(grid: GridView) -> list[str]:
    """Table 1; a row's seeds are those of its best-covered cell."""
    rows = []
    for method in grid.methods:
        by_seed = forgetting_by_seed(grid, method)
        columns = task_columns(by_seed, grid.tasks)
        seeds = max((len(v) for v in columns.values()), default=0)
        paper = _paper_row(grid, TABLE1_RELATIVE_CHANGE, method)
        cells = [_cell(columns[t], paper.get(t), seeds, signed=True)
                 for t in [*grid.tasks, AVERAGE]]
        rows.append([method_label(method), _seeds_cell(grid, seeds), *cells])
    return _table(["method", "seeds", *grid.tasks, AVERAGE], rows)


def success_table(grid: GridView) -> list[str]:
    """Each method's final success per eval task and its average over the curriculum's tasks,
    then, per task, the change against the task's expert (final - expert)."""
    rows = []
    for method in grid.methods:
        finals = final_by_seed(grid, method, "success")
        columns = task_columns(finals, grid.tasks)
        cells = [_cell(columns[t], None, len(finals)) for t in [*grid.tasks, AVERAGE]]
        cells += [_cell([v[t] for v in finals.values() if t in v], None, len(finals))
                  for t in grid.eval_tasks if t not in grid.tasks]
        changes = task_columns(forgetting_by_seed(grid, method, "success"), grid.tasks)
        cells += [_cell(changes[t], None, len(finals), signed=True) for t in grid.tasks]
        rows.append([method_label(method), _seeds_cell(grid, len(finals)), *cells])
    zero_shot = [t for t in grid.eval_tasks if t not in grid.tasks]
    header = ["method", "seeds", *grid.tasks, AVERAGE, *zero_shot,
              *(f"change, {t}" for t in grid.tasks)]
    return _table(header, rows)


def behaviour_table(grid: GridView) -> list[str]:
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
        rows.append([method_label(method), *cells])
    return _table(["method", *grid.eval_tasks], rows)


def seeds_table(grid: GridView, method: str, measure: str) -> list[str]:
    """The final policy's ``measure`` (success, distance or fall_rate) seed by seed on every
    evaluation task, then the mean and its 95 % interval over the seeds (Student's t, within
    [0, 1] for a fraction and above 0 for a distance)."""
    by_seed = final_by_seed(grid, method, measure)
    fmt = "{:.1f}" if measure == "distance" else "{:.3f}"
    rows = [[f"seed {seed}", *(fmt.format(v[t]) if t in v else MISSING
                               for t in grid.eval_tasks)] for seed, v in by_seed.items()]
    columns = [[v[t] for v in by_seed.values() if t in v] for t in grid.eval_tasks]
    rows.append(["mean", *(fmt.format(float(np.mean(c))) if c else MISSING for c in columns)])
    bounds = (0.0, np.inf) if measure == "distance" else (0.0, 1.0)
    intervals = [mean_interval(c, *bounds) for c in columns]
    rows.append(["95 % interval", *(MISSING if i is None else
                                    f"{fmt.format(i[0])} to {fmt.format(i[1])}"
                                    for i in intervals)])
    return _table([method_label(method), *grid.eval_tasks], rows)


def matrix_table(grid: GridView, method: str, measure: str = "score") -> list[str]:
    """A method's matrix of ``measure`` as a table, with the seeds each stage has finished."""
    stages, values = matrix_values(grid, method, measure)
    rows = []
    for i, stage in enumerate(stages):
        finished = int(np.any(~np.isnan(values[:, i, :]), axis=1).sum())
        cells = [_cell([v for v in values[:, i, j] if not np.isnan(v)], None, finished)
                 for j in range(len(grid.eval_tasks))]
        rows.append([f"`{stage.name}`", stage.role, _seeds_cell(grid, finished), *cells])
    return _table(["stage", "role", "seeds", *grid.eval_tasks], rows)


def _stage_uses(grid: GridView) -> dict[str, tuple[StageEntry, int, list[str]]]:
    """stage dir -> (the stage, its seed, the methods whose chains use it), in chain order."""
    uses: dict[str, tuple[StageEntry, int, list[str]]] = {}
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


def _status_row(grid: GridView, stage: StageEntry, seed: int, methods: list[str]) -> list[str]:
    """A stage's row: finished (its result), started (its last logs) or pending."""
    run = grid.out / stage.dir
    result = grid.result(stage)
    if result is not None:
        info = result.get("summary", {})
        scored = [result.get("scores", {}).get(t, {}).get("score") for t in stage.tasks]
        own = None if None in scored else sum(scored) / len(scored)
        state, steps, minutes, score = ("finished", info.get("steps"), info.get("minutes"),
                                        own)
    elif run.is_dir():
        progress = run / "progress.csv"
        state, steps, minutes, score = ("started", _last(progress, "steps"),
                                        _last(progress, "minutes"),
                                        _last(run / "eval.csv", "score"))
    else:
        state, steps, minutes, score = "pending", None, None, None
    return [f"`{stage.name}`", str(seed), ", ".join(methods), state, _number(steps, "{:,.0f}"),
            _number(minutes, "{:.1f}"), _number(score, "{:.3f}"), f"`{stage.dir}`"]


def status_table(grid: GridView) -> list[str]:
    """Every stage of the grid, once however many chains share it, with its state: a count of
    the finished, started and pending ones, then a row each."""
    uses = _stage_uses(grid)
    rows = [_status_row(grid, stage, seed, methods) for stage, seed, methods in uses.values()]
    finished = sum(row[3] == "finished" for row in rows)
    lines = [f"{finished} of {len(rows)} stages finished "
             f"({sum(row[3] == 'started' for row in rows)} started, "
             f"{sum(row[3] == 'pending' for row in rows)} pending). The score is the "
             f"stage's own (the mean of its scores on its tasks; {MISSING} for a stage not "
             "scored on them); a started stage shows its last training evaluation.",
             ""]
    return lines + _table(["stage", "seed", "used by", "state", "env steps", "training minutes",
                           "score", "dir"], rows)


def steps_table(grid: GridView) -> list[str]:
    """The paper's Figure 8 as a table: per method, each new skill's env steps to a training
    evaluation at :data:`plaid.experiment.learning.LEARNED` success, the mean over the seeds
    that reached it, and how many of the finished ones did."""
    from plaid.experiment.learning import steps_by_seed

    rows = []
    for method in grid.methods:
        if method == "tl-only-distill":  # its stages are TL-Only's
            continue
        by_seed = steps_by_seed(grid, method)
        cells = []
        for task in grid.tasks[1:]:
            finished = [s[task] for s in by_seed.values() if task in s]
            learned = [v for v in finished if v is not None]
            mean = f"{np.mean(learned) / 1e6:.2f} M" if learned else MISSING
            cells.append(f"{mean} ({len(learned)}/{len(finished)})" if finished else MISSING)
        rows.append([method_label(method), *cells])
    return _table(["method", *grid.tasks[1:]], rows)
