"""grid.json as the report reads it, on a small hand-written experiment directory."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plaid.experiment.manifest import load_grid

from .experiment_dir import (CHAINS, EVAL_TASKS, TASKS, out,  # noqa: F401 (out: a fixture)
                             stage_dir)


def test_load_grid_reads_the_chains_and_the_finished_results(out: Path) -> None:
    grid = load_grid(out)
    assert grid.tasks == TASKS and grid.eval_tasks == EVAL_TASKS and grid.seeds == [0, 1]
    stage = grid.chains["plaid"][1][2]
    assert (stage.name, stage.role, stage.tasks, stage.new_task) == (
        "distill_incline", "distill", ("flat", "incline"), None)
    # a stage shared by every method is one directory and one result
    assert {grid.chains[m][0][0].dir for m in CHAINS} == {stage_dir("rl_flat", 0)}
    assert len(grid.results) == 7  # 4 stages x 2 seeds, less multi_incline seed 1
    assert grid.result(grid.chains["multitasker"][1][1]) is None
    assert grid.result(grid.chains["parallel"][0][1]) is None


@pytest.mark.parametrize("text, message", [
    (None, "grid.json: not found"),
    ("{not json", "cannot read it as JSON"),
    (json.dumps({"tasks": ["flat"]}), "missing 'eval_tasks'"),
    (json.dumps({"tasks": [], "eval_tasks": ["flat"], "methods": ["plaid"], "seeds": [0],
                 "chains": {}}), "'tasks' is empty"),
    (json.dumps({"tasks": ["flat"], "eval_tasks": ["flat"], "methods": ["plaid"], "seeds": [0],
                 "chains": {"plaid": {}}}), r"missing '0'"),
    (json.dumps({"tasks": ["flat"], "eval_tasks": ["flat"], "methods": ["plaid"], "seeds": [0],
                 "chains": {"plaid": {"0": [{"name": "x", "role": "magic", "tasks": ["flat"],
                                             "new_task": "flat", "dir": "stages/x"}]}}}),
     "unknown stage role 'magic'"),
])
def test_load_grid_errors_name_the_file(tmp_path: Path, text: str | None, message: str) -> None:
    if text is not None:
        (tmp_path / "grid.json").write_text(text)
    with pytest.raises(ValueError, match=message) as error:
        load_grid(tmp_path)
    assert str(tmp_path / "grid.json") in str(error.value)


def test_a_manifest_of_an_older_plaid_names_the_role_kind(tmp_path: Path) -> None:
    # grid.json written before a stage's "role" was called so: "kind"
    from plaid.experiment.manifest import load_grid

    (tmp_path / "grid.json").write_text(json.dumps(
        {"tasks": ["flat"], "eval_tasks": ["flat"], "methods": ["plaid"], "seeds": [0],
         "chains": {"plaid": {"0": [{"name": "rl_flat", "kind": "rl", "tasks": ["flat"],
                                     "new_task": "flat", "dir": "stages/rl_flat-s0-x"}]}}}))
    assert [s.role for s in load_grid(tmp_path).chains["plaid"][0]] == ["rl"]
