"""Learning-curve figures from run directories (their ``eval.csv`` and ``progress.csv``)."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from plaid.io import atomic_path  # noqa: E402


def read_csv(path: str | os.PathLike) -> dict[str, list[float]]:
    """A CSV of numbers as columns; blank or non-numeric cells become NaN."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    columns: dict[str, list[float]] = {}
    for row in rows:
        for k, v in row.items():
            try:
                value = float(v)
            except (TypeError, ValueError):
                value = float("nan")
            columns.setdefault(k, []).append(value)
    return columns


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
    fig, (ax_eval, ax_train) = plt.subplots(1, 2, figsize=(10, 3.6), dpi=110)
    for run, label in zip(runs, labels):
        run = Path(run)
        if (run / "eval.csv").is_file():
            ev = read_csv(run / "eval.csv")
            ax_eval.plot(ev[x], ev["score"], marker="o", ms=3, label=label)
        if (run / "progress.csv").is_file():
            pr = read_csv(run / "progress.csv")
            ax_train.plot(pr[x], pr["reward"], label=label, lw=1.2)
    xlabel = "training minutes (2 cores)" if x == "minutes" else "env steps"
    ax_eval.set(xlabel=xlabel, ylabel="score (mean reward per step, 100 s)", ylim=(0, 1))
    ax_train.set(xlabel=xlabel, ylabel="training reward per step", ylim=(0, 1))
    for ax in (ax_eval, ax_train):
        ax.grid(alpha=0.3)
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
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", **savefig)
    finally:
        plt.close(fig)
    return path
