"""The figures of an experiment's report, as PNG files: the task x stage matrices and the paper's
Figures 2, 3, 5 and 8 (what each shows: :mod:`plaid.experiment.report`).

    figures = draw_figures(grid, report_dir / "img")   # name -> PNG path, None where no data
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from plaid.experiment.manifest import GridView, StageEntry  # noqa: E402
from plaid.experiment.measures import (MEASURES, MISSING, expert_stage, matrix,  # noqa: E402
                                       method_label, nanmean)
from plaid.viz.plots import read_csv, save_png  # noqa: E402

FILES = {"matrix": "matrix.png", "figure2": "figure2_learning.png",
         "figure3": "figure3_distillation.png", "figure5": "figure5_tl_only.png",
         "figure8": "figure8_steps_to_learn.png"}
"""The figures' names and files."""


def draw_figures(grid: GridView, img_dir: Path) -> dict[str, Path | None]:
    """Every figure of the report into ``img_dir``: name -> its PNG, or None for a figure that
    has nothing to show yet."""
    img_dir.mkdir(parents=True, exist_ok=True)
    plots = {"matrix": plot_matrix, "figure2": plot_figure2, "figure3": plot_figure3,
             "figure5": plot_figure5, "figure8": plot_figure8}
    return {name: plot(grid, img_dir / FILES[name]) for name, plot in plots.items()}


Curve = tuple[np.ndarray, np.ndarray]
"""Env steps and a score at each evaluation."""


def _curve(grid: GridView, stage: StageEntry, column: str) -> Curve | None:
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


def _score_column(stage: StageEntry, task: str) -> str:
    """The ``eval.csv`` column of a task's score: ``score`` for one task, else ``score_<task>``."""
    return "score" if len(stage.tasks) == 1 else f"score_{task}"


def _band(curves: Sequence[Curve], points: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The curves on a common step grid over all their steps: the mean and the sample std at each
    step over the curves that reach it (std NaN where fewer than two do)."""
    lo, hi = min(x[0] for x, _ in curves), max(x[-1] for x, _ in curves)
    xs = np.linspace(lo, hi, points) if hi > lo else np.array([lo])
    ys = np.stack([np.interp(xs, x, y, left=np.nan, right=np.nan) for x, y in curves])
    mean = nanmean(ys)
    count = np.sum(~np.isnan(ys), axis=0)
    squares = np.nansum((ys - mean) ** 2, axis=0)
    std = np.where(count > 1, np.sqrt(squares / np.maximum(count - 1, 1)), np.nan)
    return xs, mean, std


def _draw(ax: plt.Axes, curves: Sequence[Curve], label: str, color: str, style: str = "-"
          ) -> None:
    xs, mean, std = _band(curves)
    ax.plot(xs, mean, style, color=color, label=label, marker="o" if xs.size == 1 else None)
    ax.fill_between(xs, mean - std, mean + std, color=color, alpha=0.2, lw=0)


def _method_color(grid: GridView, method: str) -> str:
    return f"C{grid.methods.index(method) % 10}"


def _save(fig: plt.Figure, path: Path) -> Path:
    return save_png(fig, path, dpi=100)


def plot_matrix(grid: GridView, path: Path) -> Path:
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
        ax.set_title(f"{method_label(method)}: {label}", fontsize=9)
    return _save(fig, path)


def _learning_pieces(chain: list[StageEntry], task: str) -> tuple[tuple[StageEntry, str], ...]:
    """The stage that learns ``task`` and, if the next one distils it, that one: (stage, the
    ``eval.csv`` column of the task's score)."""
    expert = expert_stage(chain, task)
    if expert is None:
        return ()
    pieces = [(expert, _score_column(expert, task))]
    after = chain[chain.index(expert) + 1:]
    if after and after[0].role == "distill" and task in after[0].tasks:
        pieces.append((after[0], _score_column(after[0], task)))
    return tuple(pieces)


Track = tuple[tuple[int, tuple[tuple[StageEntry, str], ...]], ...]
"""Per seed, the pieces of a learning curve up to the one that the track draws."""


def _tracks(grid: GridView, task: str) -> dict[Track, list[str]]:
    """Figure 2's lines for a task: each track and the methods that share it."""
    tracks: dict[Track, list[str]] = {}
    for method in grid.methods:
        per_seed = {seed: _learning_pieces(grid.chain(method, seed), task) for seed in grid.seeds}
        for k in range(max(len(p) for p in per_seed.values())):
            track = tuple((seed, p[:k + 1]) for seed, p in per_seed.items() if len(p) > k)
            tracks.setdefault(track, []).append(method)
    return tracks


def _steps_done(grid: GridView, stage: StageEntry, column: str) -> float | None:
    """The env steps a stage trained for (its result, else its last evaluation)."""
    result = grid.result(stage)
    if result is not None and "steps" in result.get("summary", {}):
        return float(result["summary"]["steps"])
    curve = _curve(grid, stage, column)
    return None if curve is None else float(curve[0][-1])


def _track_curves(grid: GridView, track: Track) -> list[Curve]:
    """Each seed's curve of the track's last piece, shifted by the steps of the pieces before."""
    curves = []
    for _, pieces in track:
        before = [_steps_done(grid, *piece) for piece in pieces[:-1]]
        curve = _curve(grid, *pieces[-1])
        if curve is not None and None not in before:
            curves.append((curve[0] + sum(before), curve[1]))
    return curves


def plot_figure2(grid: GridView, path: Path) -> Path | None:
    """Figure 2: learning each new task, per method."""
    fig = figure2(grid)
    return None if fig is None else _save(fig, path)


def figure2(grid: GridView) -> plt.Figure | None:
    """:func:`plot_figure2`'s figure, or None where no task has a curve. A task whose stages
    were never evaluated while training (``eval_episodes: 0``) gets a panel that says so."""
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
        if panels[task]:
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no training evaluations\n(eval_episodes: 0)", ha="center",
                    va="center", transform=ax.transAxes, color="0.4")
    return fig


def _distill_stages(grid: GridView) -> dict[tuple[tuple[int, StageEntry], ...], list[str]]:
    """Every distillation stage (per seed) and the methods whose chains have it."""
    stages: dict[tuple[tuple[int, StageEntry], ...], list[str]] = {}
    for method in grid.methods:
        chains = {seed: grid.chain(method, seed) for seed in grid.seeds}
        for i in range(max(len(c) for c in chains.values())):
            key = tuple((seed, c[i]) for seed, c in chains.items()
                        if len(c) > i and c[i].role == "distill")
            if key:
                stages.setdefault(key, []).append(method)
    return stages


def plot_figure3(grid: GridView, path: Path) -> Path | None:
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


def plot_figure5(grid: GridView, path: Path, method: str = "tl-only") -> Path | None:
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
    ax.set(title=f"{method_label(method)}: the policy after each stage", xlabel="stage",
           ylabel="score", ylim=(0, 1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, title="scored on", title_fontsize=7, loc="center left",
              bbox_to_anchor=(1.0, 0.5))
    return _save(fig, path)


def plot_figure8(grid: GridView, path: Path) -> Path | None:
    """Figure 8: env steps to learn each new skill against the number of skills so far, per
    method that learns skills one by one (:mod:`plaid.experiment.learning`): each seed a dot,
    the line through the mean of the seeds that learned it, and how many did."""
    from plaid.experiment.learning import LEARNED, steps_by_seed

    methods = [m for m in grid.methods if m != "tl-only-distill"]  # TL-Only's stages
    drawn = False
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for k, method in enumerate(methods):
        color = _method_color(grid, method)
        by_seed = steps_by_seed(grid, method)
        means = []
        for i, task in enumerate(grid.tasks[1:], start=2):
            finished = [s[task] for s in by_seed.values() if task in s]
            learned = [v for v in finished if v is not None]
            x = i + 0.08 * (k - (len(methods) - 1) / 2)
            ax.plot([x] * len(learned), learned, "o", ms=3, alpha=0.5, color=color)
            means.append(float(np.mean(learned)) if learned else np.nan)
            if learned:
                ax.annotate(f"{len(learned)}/{len(finished)}", (x, means[-1]), fontsize=6,
                            color=color, xytext=(3, 3), textcoords="offset points")
        drawn |= not np.isnan(means).all()
        ax.plot(range(2, len(grid.tasks) + 1), means, "-", marker="s", color=color,
                label=method_label(method))
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xticks(range(2, len(grid.tasks) + 1),
                  [f"{i}: {t}" for i, t in enumerate(grid.tasks[1:], start=2)], fontsize=8)
    ax.set(title=f"Env steps to a training evaluation at {LEARNED:.0%} success",
           xlabel="skills so far: the new one", ylabel="env steps of its stage")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)
