"""Learning-curve figures from run directories (their ``eval.csv`` and ``progress.csv``)."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from plaid.outputs import output_path  # noqa: E402


def read_csv(path: str | os.PathLike) -> dict[str, list[float]]:
    """A CSV of numbers as columns; blank or non-numeric cells become NaN. ``ValueError``
    naming the file for one that is not text."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except UnicodeDecodeError:
        raise ValueError(f"{path} is not a CSV file (not text)") from None
    except csv.Error as err:
        raise ValueError(f"{path} is not a CSV file ({err})") from None
    columns: dict[str, list[float]] = {}
    for row in rows:
        for k, v in row.items():
            try:
                value = float(v)
            except (TypeError, ValueError):
                value = float("nan")
            columns.setdefault(k, []).append(value)
    return columns


def _columns(path: Path, x: str, y: str) -> tuple[list[float], list[float]] | None:
    """Columns ``x`` and ``y`` of the CSV ``path``, or None where it, or they, or any row, are
    missing."""
    if not path.is_file():
        return None
    data = read_csv(path)
    return (data[x], data[y]) if data.get(x) and data.get(y) else None


def learning_curves(runs: Sequence[str | os.PathLike], path: str | os.PathLike,
                    labels: Sequence[str] | None = None, x: str = "minutes",
                    title: str | None = None) -> Path:
    """Two panels: evaluation score (100 s episodes) and mean training reward per step, against
    training minutes (or env ``steps``), one line per run. Written atomically as PNG."""
    if x not in ("minutes", "steps"):
        raise ValueError(f"x must be 'minutes' or 'steps', got {x!r}")
    labels = list(labels) if labels else [Path(r).name for r in runs]
    if len(labels) != len(runs):
        raise ValueError(f"{len(labels)} labels for {len(runs)} runs")
    curves = [(label, _columns(Path(run) / "eval.csv", x, "score"),
               _columns(Path(run) / "progress.csv", x, "reward"))
              for run, label in zip(runs, labels)]
    empty = [str(run) for run, (_, ev, pr) in zip(runs, curves) if ev is None and pr is None]
    if empty:
        raise ValueError(f"nothing to plot: no rows with {x} and a score or reward in "
                         f"eval.csv or progress.csv of {', '.join(empty)}")
    fig, (ax_eval, ax_train) = plt.subplots(1, 2, figsize=(10, 3.6), dpi=110)
    for label, ev, pr in curves:
        if ev is not None:
            ax_eval.plot(*ev, marker="o", ms=3, label=label)
        if pr is not None:
            ax_train.plot(*pr, label=label, lw=1.2)
    xlabel = "training minutes (2 cores)" if x == "minutes" else "env steps"
    ax_eval.set(xlabel=xlabel, ylabel="score (mean reward per step, 100 s)", ylim=(0, 1))
    ax_train.set(xlabel=xlabel, ylabel="training reward per step", ylim=(0, 1))
    for ax in (ax_eval, ax_train):
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return save_png(fig, path)


def save_png(fig: plt.Figure, path: str | os.PathLike, **savefig) -> Path:
    """Lay ``fig`` out tight, write it as the PNG ``path`` atomically (``savefig``: more of
    ``Figure.savefig``'s arguments) and close it; returns the path."""
    fig.tight_layout()
    path = Path(path)
    try:
        with output_path(path) as tmp:
            fig.savefig(tmp, format="png", **savefig)
    finally:
        plt.close(fig)
    return path
