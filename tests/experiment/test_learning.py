"""Env steps to learn each new skill (the paper's Figure 8), read from the stages' eval.csv."""

from __future__ import annotations

import json

import pytest

from plaid.experiment.figures import plot_figure8
from plaid.experiment.learning import steps_by_seed
from plaid.experiment.manifest import load_grid
from plaid.experiment.publish import chain_record
from plaid.experiment.tables import steps_table

STAGES = {  # name -> (role, tasks, new task, eval.csv's rows or None, finished)
    "rl_flat": ("rl", ["flat"], "flat", None, True),
    "tl_incline": ("tl", ["incline"], "incline",
                   "steps,success\n100,0.5\n200,0.9\n300,1.0\n", True),
    "distill_incline": ("distill", ["flat", "incline"], None, None, True),
    "multi_incline": ("multitask", ["flat", "incline"], "incline",
                      "steps,success,success_flat,success_incline\n100,0.9,1.0,0.8\n"
                      "400,0.95,1.0,0.9\n", True),
    "rl_incline": ("rl", ["incline"], "incline", "steps,success\n100,0.2\n200,0.4\n", True),
}
CHAINS = {"plaid": ["rl_flat", "tl_incline", "distill_incline"],
          "multitasker": ["rl_flat", "multi_incline"], "parallel": ["rl_flat", "rl_incline"]}
SCORES = {"success": 1.0, "fall_rate": 0.0, "distance": 100.0, "score": 0.9}


@pytest.fixture
def grid(tmp_path):
    chains = {}
    for method, names in CHAINS.items():
        chains[method] = {"0": [], "1": []}
        for seed in ("0", "1"):
            for name in names:
                role, tasks, new, rows, finished = STAGES[name]
                run = tmp_path / "stages" / f"{name}-s{seed}-0123456789"
                run.mkdir(parents=True, exist_ok=True)
                if rows:
                    (run / "eval.csv").write_text(rows)
                if finished and not (seed == "1" and name == "rl_incline"):  # still running
                    result = {"summary": {"steps": 400, "minutes": 1.0}, "wall_minutes": 1.0,
                              "scores": {t: SCORES for t in ["flat", "incline", "mixed"]}}
                    (run / "result.json").write_text(json.dumps(result))
                chains[method][seed].append({"name": name, "role": role, "tasks": tasks,
                                             "new_task": new, "dir": f"stages/{run.name}"})
    (tmp_path / "grid.json").write_text(json.dumps({
        "tasks": ["flat", "incline"], "eval_tasks": ["flat", "incline", "mixed"],
        "methods": list(CHAINS), "seeds": [0, 1], "chains": chains}))
    return load_grid(tmp_path)


def test_the_first_evaluation_at_the_bar_on_the_new_skill(grid):
    assert steps_by_seed(grid, "plaid") == {0: {"incline": 200}, 1: {"incline": 200}}
    # MultiTasker's stage counts its new task's own success, not the mean over its tasks
    assert steps_by_seed(grid, "multitasker")[0] == {"incline": 400}
    # never at the bar: None; not finished: absent
    assert steps_by_seed(grid, "parallel") == {0: {"incline": None}, 1: {}}


def test_the_table_the_figure_and_the_summary_say_so(grid, tmp_path):
    table = "\n".join(steps_table(grid))
    assert "| plaid (PLAiD) | 0.00 M (2/2) |" in table  # 200 env steps
    assert "(0/1)" in table  # Parallel: one seed finished, and it did not learn incline
    assert plot_figure8(grid, tmp_path / "f8.png").is_file()
    assert chain_record(grid, "plaid", 0)["steps_to_learn"] == {"incline": 200}
    assert chain_record(grid, "plaid", 0)["stages"]["tl_incline"]["incline"] == SCORES
