"""The report's numbers (Tables 1 and 2, the matrix, the summary), on a small hand-written
experiment directory."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from plaid.experiment.manifest import load_grid
from plaid.experiment.measures import final_scores, forgetting, matrix, summary
from plaid.experiment.paper import TABLE1_RELATIVE_CHANGE

from .experiment_dir import EVAL_TASKS, out, stage_dir  # noqa: F401 (out: a fixture)


def test_final_scores_are_table_2_over_finished_seeds(out: Path) -> None:
    grid = load_grid(out)
    plaid = final_scores(grid, "plaid")
    assert plaid["flat"] == pytest.approx([0.99, 0.88])
    assert plaid["incline"] == pytest.approx([0.77, 0.54])
    assert plaid["average"] == pytest.approx([0.88, 0.71])
    assert final_scores(grid, "tl-only")["average"] == pytest.approx([0.65, 0.50])
    # the MultiTasker's seed 1 has not finished: left out; Parallel has no finished seed
    multi = final_scores(grid, "multitasker")
    assert multi.keys() == {"flat", "incline", "average"}
    assert (multi["flat"], multi["incline"]) == ([0.85], [0.50])
    assert multi["average"] == pytest.approx([0.675])
    assert final_scores(grid, "parallel") == {"flat": [], "incline": [], "average": []}
    with pytest.raises(ValueError, match="no method 'nope'"):
        final_scores(grid, "nope")


def test_forgetting_is_relative_change_from_the_first_stage_that_learned_the_task(out: Path
                                                                                   ) -> None:
    grid = load_grid(out)
    plaid = forgetting(grid, "plaid")
    # flat's expert is rl_flat; incline's is tl_incline (the distillation has new_task null)
    assert plaid["flat"] == pytest.approx([(0.99 - 0.9) / 0.9, (0.88 - 0.8) / 0.8])
    assert plaid["incline"] == pytest.approx([(0.77 - 0.7) / 0.7, (0.54 - 0.6) / 0.6])
    assert plaid["average"] == pytest.approx([0.1, 0.0])
    # TL-Only forgets flat (negative, as the paper's sign), and its last expert is its final
    tl_only = forgetting(grid, "tl-only")
    assert tl_only["flat"] == pytest.approx([-1 / 3, -0.5])
    assert all(v < 0 for v in tl_only["flat"]) and TABLE1_RELATIVE_CHANGE["tl-only"]["flat"] < 0
    assert tl_only["incline"] == pytest.approx([0.0, 0.0])
    # multi_incline also trains on flat, but flat's expert is the first to learn it: rl_flat
    multi = forgetting(grid, "multitasker")
    assert multi["flat"] == pytest.approx([(0.85 - 0.9) / 0.9])
    assert multi["incline"] == pytest.approx([0.0])


def _with_episodes(out: Path, stage: str, seed: int, task: str, scores: list[float],
                   successes: list[bool]) -> None:
    path = out / stage_dir(stage, seed) / "result.json"
    result = json.loads(path.read_text())
    result["scores"][task].update(scores=scores, successes=successes, score=float(np.mean(scores)),
                                  success=float(np.mean(successes)))
    path.write_text(json.dumps(result))


def test_the_change_against_the_expert_is_on_the_expert_s_terrains(out: Path) -> None:
    # seed 0's incline expert scored on 2 terrains, the final policy on 4 whose first 2 are
    # the expert's: the change is on those 2 (the other two are harder for any policy)
    _with_episodes(out, "tl_incline", 0, "incline", [0.8, 0.6], [True, True])
    _with_episodes(out, "distill_incline", 0, "incline", [0.7, 0.6, 0.2, 0.1],
                   [True, False, False, False])
    grid = load_grid(out)
    assert forgetting(grid, "plaid")["incline"][0] == pytest.approx((0.65 - 0.7) / 0.7)
    success = summary(grid, "plaid", seed=0)
    assert success["success_change"]["incline"] == pytest.approx(0.5 - 1.0)
    assert success["success"]["incline"] == pytest.approx(0.25)  # the final's own: all 4
    # seed 1 has no per-episode lists: the means, as before
    assert forgetting(grid, "plaid")["incline"][1] == pytest.approx((0.54 - 0.6) / 0.6)


def test_matrix_is_each_stage_on_each_eval_task_mean_over_seeds(out: Path) -> None:
    grid = load_grid(out)
    rows, cols, values = matrix(grid, "plaid")
    assert rows == ["rl_flat", "tl_incline", "distill_incline"] and cols == EVAL_TASKS
    np.testing.assert_allclose(values, [[0.85, 0.25, 0.15], [0.50, 0.65, 0.35],
                                        [0.935, 0.655, 0.45]])
    _, _, multi = matrix(grid, "multitasker")
    np.testing.assert_allclose(multi[1], [0.85, 0.50, 0.30])  # seed 0 alone
    rows, _, parallel = matrix(grid, "parallel")
    assert rows == ["rl_flat", "rl_incline"] and np.isnan(parallel[1]).all()


def test_summary_is_the_headline_numbers(out: Path) -> None:
    grid = load_grid(out)
    s = summary(grid)
    assert s["method"] == "plaid" and s["seeds"] == 2
    assert s["scores"] == pytest.approx({"flat": 0.935, "incline": 0.655})
    assert s["average"] == pytest.approx(0.795)
    assert s["forgetting"] == pytest.approx({"flat": 0.1, "incline": 0.0, "average": 0.05},
                                            abs=1e-4)
    assert s["mixed"] == pytest.approx(0.45)
    # success: distill_incline's flat 1, 1; incline 1, 0.2; mixed 0.2, 0.2
    assert s["success"] == pytest.approx({"flat": 1.0, "incline": 0.6, "mixed": 0.2})
    assert s["success_average"] == pytest.approx(0.8)
    assert s["distance"] == pytest.approx({"flat": 93.5, "incline": 65.5, "mixed": 45.0})
    assert s["fall_rate"] == pytest.approx({"flat": 0.0, "incline": 0.0, "mixed": 0.0})
    # against the experts: rl_flat's flat 1, 1; tl_incline's incline 1, 1 -> 0 and -0.4
    assert s["success_change"] == pytest.approx({"flat": 0.0, "incline": -0.4})
    one = summary(grid, "plaid", seed=1)
    assert one["seeds"] == 1 and one["average"] == pytest.approx(0.71)
    assert one["mixed"] == pytest.approx(0.40)
    missing = summary(grid, "parallel")
    assert missing["seeds"] == 0 and missing["average"] is None and missing["mixed"] is None
    json.dumps(missing)  # the CLI prints it as one JSON line
    with pytest.raises(ValueError, match="no seed 7"):
        summary(grid, seed=7)
