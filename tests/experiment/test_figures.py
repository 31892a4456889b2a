"""The report's figures: which lines Figure 2 draws, and curves on a common step grid."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from plaid.experiment import figures
from plaid.experiment.manifest import load_grid

from .experiment_dir import out  # noqa: F401 (out: a fixture)


def test_figure2_draws_a_shared_stage_once_and_the_distillation_after_it(out: Path) -> None:
    grid = load_grid(out)
    tracks = figures._tracks(grid, "incline")
    by_stage = {track[0][1][-1][0].name: methods for track, methods in tracks.items()}
    assert by_stage == {"tl_incline": ["plaid", "tl-only"], "distill_incline": ["plaid"],
                        "multi_incline": ["multitasker"], "rl_incline": ["parallel"]}
    distill = next(t for t in tracks if t[0][1][-1][0].name == "distill_incline")
    curves = figures._track_curves(grid, distill)
    # shifted by the 2000 steps of tl_incline, and the column of incline's score
    assert curves[0][0].tolist() == [2000, 3000, 4000]
    assert curves[0][1] == pytest.approx([0.0, 0.385, 0.77])
    multi = next(t for t in tracks if t[0][1][-1][0].name == "multi_incline")
    assert [c[1][-1] for c in figures._track_curves(grid, multi)] == pytest.approx([0.5, 0.5])


def test_band_interpolates_onto_a_common_step_grid() -> None:
    a = (np.array([0.0, 10.0]), np.array([0.0, 1.0]))
    b = (np.array([0.0, 5.0]), np.array([0.0, 1.0]))  # stops early
    xs, mean, std = figures._band([a, b], points=3)
    assert xs.tolist() == [0.0, 5.0, 10.0]
    assert mean == pytest.approx([0.0, 0.75, 1.0])
    assert std[1] == pytest.approx(np.std([0.5, 1.0], ddof=1)) and math.isnan(std[2])


def test_figure2_says_where_a_task_was_never_evaluated(out: Path) -> None:
    import dataclasses

    grid = load_grid(out)  # a third task that no stage has learned: nothing evaluated it
    fig = figures.figure2(dataclasses.replace(grid, tasks=[*grid.tasks, "steps"]))
    panels = {ax.get_title(): ax for ax in fig.axes}
    assert [t.get_text() for t in panels["learning steps"].texts] == [
        "no training evaluations\n(eval_episodes: 0)"]
    assert panels["learning steps"].get_legend() is None and not panels["learning steps"].lines
    assert panels["learning incline"].lines and not panels["learning incline"].texts
    figures.plt.close(fig)
