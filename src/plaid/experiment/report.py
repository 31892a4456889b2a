"""The report of an experiment directory: the paper's tables, a task x stage matrix and figures.

    grid = load_grid("out/experiment")
    final_scores(grid, "plaid")      # {"flat": [0.91, 0.90], ..., "average": [...]}, over seeds
    write_report("out/experiment")   # out/experiment/report/{report.md, report.html, img/*.png}

The directory is the one the experiment runner writes: ``grid.json`` (the curriculum's tasks, the
evaluation tasks, the methods, the seeds and each (method, seed)'s chain of stages) and
``stages/<dir>/`` per training run, with ``eval.csv`` while it trains and ``result.json`` once it
has finished (a stage dir may be shared by several methods' chains). A partly finished grid gives
a partial report: what is missing is shown as "—" and left out of every mean.

This module assembles the pages; :mod:`~plaid.experiment.manifest` reads the directory
(:func:`load_grid`), :mod:`~plaid.experiment.measures` computes the numbers (:func:`final_scores`,
:func:`forgetting`, :func:`matrix`, :func:`summary`, importable from here too),
:mod:`~plaid.experiment.tables` writes the tables, :mod:`~plaid.experiment.figures` draws the
figures and :mod:`~plaid.experiment.html_page` turns the Markdown into the self-contained HTML
page.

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

from plaid.experiment.claims import claims_table
from plaid.experiment.figures import FILES, draw_figures
from plaid.experiment.html_page import MIME, image_line, markdown_to_html
from plaid.experiment.manifest import GridView, StageEntry, load_grid
from plaid.experiment.measures import (AVERAGE, MISSING, final_scores, forgetting, matrix,
                                       method_label, summary)
from plaid.experiment.learning import LEARNED
from plaid.experiment.tables import (behaviour_table, matrix_table, seeds_table, status_table,
                                     steps_table, success_table, table1, table2)
from plaid.outputs import check_outputs, write_output_text

__all__ = ["AVERAGE", "FIGURE7", "MISSING", "GridView", "StageEntry", "final_scores", "forgetting",
           "load_grid", "matrix", "summary", "write_report"]

FIGURE7 = {"final_mixed.gif": "Figure 7: the final policy on mixed terrain",
           "final_mixed_strip.png": "Figure 7: still frames of the final policy on mixed terrain"}
"""The renders of the final policy on mixed terrain (in the report directory) that the report
embeds when present, and their captions."""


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


def _trained_in_pieces(grid: GridView) -> dict[str, tuple[list[str], list[str]]]:
    """Each evaluation task that a finished distillation trains on in pieces (``routed_tasks``
    in its ``config.yaml``) -> (the pieces' terrains, those stages' names). Each finished
    stage is read once, however many chains share it."""
    from plaid.config import read_yaml

    out: dict[str, tuple[list[str], list[str]]] = {}
    for stage_dir, result in grid.results.items():
        path = grid.out / stage_dir / "config.yaml"
        if result.get("role") != "distill" or not path.is_file():
            continue
        config = read_yaml(path) or {}
        pieces = ((config.get("env") or {}).get("training") or {}).get("terrains") or {}
        for task in config.get("routed_tasks") or ():
            kinds, stages = out.setdefault(task, ([], []))
            kinds += [k for k in pieces.get(task, {}).get("terrains", []) if k not in kinds]
            if result["stage"] not in stages:
                stages.append(result["stage"])
    return out


def _markdown(grid: GridView, report_dir: Path, figures: dict[str, Path | None],
              renders: dict[str, Path]) -> str:
    zero_shot = ", ".join(t for t in grid.eval_tasks if t not in grid.tasks) or "nothing else"
    pieces = _trained_in_pieces(grid)
    trained = "; ".join(f"{task}'s {' and '.join(kinds)} pieces trained on by "
                        f"{', '.join(stages)}" for task, (kinds, stages) in pieces.items())
    lines = [
        "# PLAiD reproduction: experiment report", "",
        f"Experiment `{grid.out}`: curriculum {' → '.join(grid.tasks)}; every policy is also "
        f"scored on {zero_shot} ({trained or 'never trained on'}); methods "
        f"{', '.join(grid.methods)}; seeds "
        f"{', '.join(map(str, grid.seeds))}.", "",
        "## Definitions", "", *_definitions(), "", *_scoring(grid),
        "Cells are mean ± std over seeds (no ± with one seed), `[n=k]` where a cell has fewer "
        f"seeds than its row, and the paper's value in parentheses; {MISSING} is not finished.",
        "",
        "## Status", "", *status_table(grid), "",
        "## Success: does the final policy cross each terrain?", "",
        f"The fraction of evaluation episodes that covered {_success_bar(grid)} without "
        "falling, then the change against each task's expert (final - expert, both on the "
        "expert's scoring terrains).", "",
        *success_table(grid), "",
        "## Table 2: the final policy's score (the paper's measure)", "", *table2(grid), "",
        "## Table 1: relative change of each task's score, final vs expert (forgetting)", "",
        *table1(grid), "",
        "## The paper's claims", "",
        "Each a difference between PLAiD and another method, paired by seed, signed so that "
        "a positive one supports the claim; the verdict reads the 95 % interval (Student's "
        "t): `holds` above 0, `the opposite holds` below, `not shown` across it "
        "(`plaid.experiment.claims`).", "",
        *claims_table(grid), "",
        "## What the final policy does", "",
        f"Falls and distance walked per evaluation episode ({_episode_length(grid)}), mean "
        "over seeds.", "",
        *behaviour_table(grid), "",
        "## Seed by seed", "",
        "The final policy of each seed on every evaluation task, then the mean over the "
        "seeds and its 95 % interval (Student's t; none with one seed).", "",
    ]
    for method in grid.methods:
        for measure, what in (("success", "success"), ("distance", "distance walked (m)"),
                              ("fall_rate", "falls (fraction of episodes)")):
            lines += [f"### {method_label(method)}: {what}", "",
                      *seeds_table(grid, method, measure), ""]
    lines += [
        "## The task x stage matrix", "",
        "Each stage's policy on every evaluation task, mean over the seeds where it "
        "finished: success, then the paper's score.", "",
    ]
    for method in grid.methods:
        lines += [f"### {method_label(method)}: success", "",
                  *matrix_table(grid, method, "success"), "",
                  f"### {method_label(method)}: score", "", *matrix_table(grid, method), ""]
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
    lines += ["## Figure 8: samples to learn each new skill", "",
              "Env steps of the stage that learns each skill (PLAiD's and TL-Only's transfer, "
              "MultiTasker's RL over every skill so far, Parallel's RL from scratch) to its "
              f"first training evaluation at {LEARNED:.0%} success on it: the mean over the "
              "seeds that reached it, then how many of the finished seeds did. A PLAiD skill "
              "also costs its distillation's fixed budget.", "", *steps_table(grid), ""]
    lines += _image("Figure 8: env steps to learn each new skill, against the skills so far",
                    figures["figure8"], report_dir, "no finished stage that learns a skill.")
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
                 extra_images: dict[str, Path] | None = None, force: bool = False) -> Path:
    """Write ``report.md``, ``report.html`` (self-contained) and ``img/*.png`` for the
    experiment in ``out``, into ``report_dir`` (default ``out/report``); a partly finished
    experiment gives a partial report. Figure 7 embeds ``final_mixed.gif`` and
    ``final_mixed_strip.png`` from ``report_dir`` where present, and ``extra_images``
    (caption -> image path; PNG, GIF or JPEG) after them, each file once. In another folder
    than ``out/report``, existing files are written over only where plaid wrote them, or with
    ``force`` (:func:`plaid.outputs.check_outputs`). Returns the path of ``report.md``."""
    grid = load_grid(out)
    report_dir = Path(report_dir) if report_dir is not None else grid.out / "report"
    img = report_dir / "img"
    if report_dir.resolve() != (grid.out / "report").resolve():
        check_outputs([report_dir / "report.md", report_dir / "report.html",
                       *(img / name for name in FILES.values())], force, "--dest")
    img.mkdir(parents=True, exist_ok=True)
    renders = {caption: report_dir / name for name, caption in FIGURE7.items()
               if (report_dir / name).is_file()}
    shown = {p.resolve() for p in renders.values()}
    for caption, path in (extra_images or {}).items():
        if _embeddable(Path(path), caption).resolve() not in shown:
            renders[caption] = Path(path)
    figures = draw_figures(grid, img)
    markdown = _markdown(grid, report_dir, figures, renders)
    write_output_text(report_dir / "report.md", markdown + "\n")
    write_output_text(report_dir / "report.html", markdown_to_html(markdown, report_dir))
    return report_dir / "report.md"
