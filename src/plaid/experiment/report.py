"""The report of an experiment directory: the paper's tables, a task x stage matrix and figures.

    grid = load_grid("out/experiment")
    final_scores(grid, "plaid")      # {"flat": [0.91, 0.90], ..., "average": [...]}, over seeds
    write_report("out/experiment")   # out/experiment/report/{report.md, report.html, img/*.png}

The directory is the one the experiment runner writes: ``grid.json`` (the curriculum's tasks, the
evaluation tasks, the methods, the seeds and each (method, seed)'s chain of stages) and
``stages/<dir>/`` per training run, with ``eval.csv`` while it trains and ``result.json`` once it
has finished (a stage dir may be shared by several methods' chains). A partly finished grid gives
a partial report: what is missing is shown as "—" and left out of every mean.

This module writes the tables and the pages; :mod:`~plaid.experiment.manifest` reads the
directory (:func:`load_grid`), :mod:`~plaid.experiment.measures` computes the numbers
(:func:`final_scores`, :func:`forgetting`, :func:`matrix`, :func:`summary`, importable from here
too), :mod:`~plaid.experiment.figures` draws the figures and :mod:`~plaid.experiment.html_page`
turns the Markdown into the self-contained HTML page.

Definitions:

- **success**: the fraction of a policy's evaluation episodes (the paper's 100 s unless
  ``evaluation.seconds`` says otherwise: "Scored" below) that covered at least 80 %
  (``evaluation.success_fraction``) of the distance the target speed covers (80 m in 100 s at
  1 m/s) without falling; the measure of a skill. A stage's ``result.json`` holds it for every
  evaluation task, with the fall rate, the mean distance (m), the speed while upright, 95 %
  intervals and the settings it was scored with.
- **score** (the paper's measure): a policy's mean reward per control step over its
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
  both its final policy and that task's expert have finished. Paired: both are measured on the
  terrains the expert was scored on, which are the first of the final policy's (same scoring
  seed), so a change is the policy's, not the terrains'.
- **success table**: the final policy's success per task (Table 2's twin), and the change of
  success, final - expert on the expert's terrains (Table 1's twin, a difference of fractions).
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

import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from plaid.experiment.figures import draw_figures
from plaid.experiment.html_page import MIME, image_line, markdown_to_html
from plaid.experiment.manifest import GridView, StageEntry, load_grid
from plaid.experiment.measures import (AVERAGE, MISSING, final_by_seed, final_scores,
                                       forgetting, forgetting_by_seed, matrix, matrix_values,
                                       method_label, summary, task_columns)
from plaid.experiment.paper import PAPER_CURRICULUM, TABLE1_RELATIVE_CHANGE, TABLE2_FINAL_SCORE
from plaid.io import atomic_write_text
from plaid.viz.plots import read_csv

__all__ = ["AVERAGE", "FIGURE7", "MISSING", "GridView", "StageEntry", "final_scores", "forgetting",
           "load_grid", "matrix", "summary", "write_report"]

FIGURE7 = {"final_mixed.gif": "Figure 7: the final policy on mixed terrain (never trained on)",
           "final_mixed_strip.png": "Figure 7: still frames of the final policy on mixed terrain"}
"""The renders of the final policy on mixed terrain (in the report directory) that the report
embeds when present, and their captions."""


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


def _seeds_cell(grid: GridView, finished: int) -> str:
    return f"{finished}/{len(grid.seeds)}"


def _paper_row(grid: GridView, table: dict[str, dict[str, float]], method: str) -> dict:
    """The paper's numbers for ``method``'s row, where the curriculum is the paper's (the
    same tasks in the same order); none for another, whose final policy learned other
    skills."""
    return table.get(method, {}) if tuple(grid.tasks) == PAPER_CURRICULUM else {}


def _table2(grid: GridView) -> list[str]:
    """Table 2, with a column per zero-shot eval task after the average."""
    zero_shot = [t for t in grid.eval_tasks if t not in grid.tasks]
    header = ["method", "seeds", *grid.tasks, AVERAGE, *(f"{t} (zero-shot)" for t in zero_shot)]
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


def _table1(grid: GridView) -> list[str]:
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


def _success_table(grid: GridView) -> list[str]:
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
    header = ["method", "seeds", *grid.tasks, AVERAGE, *(f"{t} (zero-shot)" for t in zero_shot),
              *(f"change, {t}" for t in grid.tasks)]
    return _table(header, rows)


def _behaviour_table(grid: GridView) -> list[str]:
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


def _matrix_table(grid: GridView, method: str, measure: str = "score") -> list[str]:
    """A method's matrix of ``measure`` as a table, with the seeds each stage has finished."""
    stages, values = matrix_values(grid, method, measure)
    rows = []
    for i, stage in enumerate(stages):
        finished = int(np.any(~np.isnan(values[:, i, :]), axis=1).sum())
        cells = [_cell([v for v in values[:, i, j] if not np.isnan(v)], None, finished)
                 for j in range(len(grid.eval_tasks))]
        rows.append([f"`{stage.name}`", stage.kind, _seeds_cell(grid, finished), *cells])
    return _table(["stage", "kind", "seeds", *grid.eval_tasks], rows)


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


def _status(grid: GridView) -> list[str]:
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


def _scoring(grid: GridView) -> list[str]:
    """How this experiment's scores were made, from the settings each score records (none for
    the results of an older plaid): one line per distinct setting."""
    counts: dict[tuple, int] = {}
    for result in grid.results.values():
        for score in result.get("scores", {}).values():
            if isinstance(score.get("scoring"), dict):
                key = tuple(sorted(score["scoring"].items()))
                counts[key] = counts.get(key, 0) + 1
    lines = []
    for key, n in counts.items():
        c = dict(key)
        lines.append(
            f"Scored: episodes of {c.get('seconds', '?'):g} s on terrains from seed "
            f"{c.get('seed', '?')}, success at {100 * c.get('success_fraction', math.nan):g} % "
            f"of the target distance, each stage's `{c.get('checkpoint', '?')}` checkpoint"
            + (f" ({n} of the scores)" if len(counts) > 1 else "") + ".")
    return lines + [""] if lines else []


def _settings(grid: GridView) -> dict | None:
    """The scoring settings every recorded score shares; None where they differ or none is
    recorded."""
    found = {tuple(sorted(score["scoring"].items()))
             for result in grid.results.values() for score in result.get("scores", {}).values()
             if isinstance(score.get("scoring"), dict)}
    return dict(found.pop()) if len(found) == 1 else None


def _success_bar(grid: GridView) -> str:
    """What an episode must cover to succeed, in this experiment's settings."""
    c = _settings(grid)
    if c is None or "success_fraction" not in c:
        return "the success fraction of the target distance (the Scored line above)"
    return f"{100 * c['success_fraction']:g} % of the target distance"


def _episode_length(grid: GridView) -> str:
    c = _settings(grid)
    if c is None or "seconds" not in c:
        return "episodes as the Scored line above says"
    return f"episodes of {c['seconds']:g} s; the target distance is the target speed times that"


def _image(caption: str, path: Path | None, report_dir: Path, absent: str = "") -> list[str]:
    """An image's Markdown line (its path relative to the report), or ``absent`` without one."""
    if path is None:
        return [f"{caption}: {absent}", ""]
    return [image_line(caption, os.path.relpath(path.resolve(), report_dir.resolve())), ""]


def _markdown(grid: GridView, report_dir: Path, figures: dict[str, Path | None],
              renders: dict[str, Path]) -> str:
    zero_shot = ", ".join(t for t in grid.eval_tasks if t not in grid.tasks) or "nothing else"
    lines = [
        "# PLAiD reproduction: experiment report", "",
        f"Experiment `{grid.out}`: curriculum {' → '.join(grid.tasks)}; every policy is also "
        f"scored on {zero_shot} (never trained on); methods {', '.join(grid.methods)}; seeds "
        f"{', '.join(map(str, grid.seeds))}.", "",
        "## Definitions", "", *_definitions(), "", *_scoring(grid),
        "Cells are mean ± std over seeds (no ± with one seed), `[n=k]` where a cell has fewer "
        f"seeds than its row, and the paper's value in parentheses; {MISSING} is not finished.",
        "",
        "## Status", "", *_status(grid), "",
        "## Success: does the final policy cross each terrain?", "",
        f"The fraction of evaluation episodes that covered {_success_bar(grid)} without "
        "falling, then the change against each task's expert (final - expert, both on the "
        "expert's scoring terrains).", "",
        *_success_table(grid), "",
        "## Table 2: the final policy's score (the paper's measure)", "", *_table2(grid), "",
        "## Table 1: relative change of each task's score, final vs expert (forgetting)", "",
        *_table1(grid), "",
        "## What the final policy does", "",
        f"Falls and distance walked per evaluation episode ({_episode_length(grid)}), mean "
        "over seeds.", "",
        *_behaviour_table(grid), "",
        "## The task x stage matrix", "",
        "Each stage's policy on every evaluation task, mean over the seeds where it "
        "finished: success, then the paper's score.", "",
    ]
    for method in grid.methods:
        lines += [f"### {method_label(method)}: success", "",
                  *_matrix_table(grid, method, "success"), "",
                  f"### {method_label(method)}: score", "", *_matrix_table(grid, method), ""]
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


def _embeddable(path: Path, caption: str) -> Path:
    """The path of an image that the HTML can embed; else a ValueError that names it."""
    if not path.is_file():
        raise ValueError(f"{path}: no such image (given for {caption!r})")
    if path.suffix.lower() not in MIME:
        raise ValueError(f"{path}: cannot embed a {path.suffix or 'suffix-less'} file "
                         f"(one of {', '.join(MIME)})")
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
    figures = draw_figures(grid, img)
    markdown = _markdown(grid, report_dir, figures, renders)
    atomic_write_text(report_dir / "report.md", markdown + "\n")
    atomic_write_text(report_dir / "report.html", markdown_to_html(markdown, report_dir))
    return report_dir / "report.md"
