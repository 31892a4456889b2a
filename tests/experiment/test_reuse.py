"""`plaid experiment --reuse OTHER`: the finished stages another experiment shares with this grid
are linked in, not trained again, and the other experiment is left as it was."""

from __future__ import annotations

import json

import pytest

from plaid.cli import main
from plaid.config import ConfigError
from plaid.experiment.config import load_experiment
from plaid.experiment.grid import build_grid
from plaid.experiment.reuse import reusable, reuse_stages
from plaid.io import atomic_write_text


@pytest.fixture
def grid_and_source(tmp_path):
    grid = build_grid(load_experiment("compare"), tmp_path / "compare", seeds=[0])
    names = {job.stage.name: job.dir.name for job in grid.chains["plaid"][0]}
    source = tmp_path / "plaid"
    for stage in ("rl_flat", "tl_incline"):  # finished in the other experiment
        run = source / "stages" / names[stage]
        (run / "checkpoints").mkdir(parents=True)
        (run / "checkpoints" / "best.pt").write_bytes(b"weights")
        (run / "result.json").write_text(json.dumps({"stage": stage}))
    (source / "stages" / names["distill_incline"]).mkdir()  # started there, not finished
    (source / "stages" / "rl_flat-s0-ffffffffff").mkdir()  # another computation
    return grid, source, names


def test_finished_shared_stages_are_linked_in_and_the_source_is_untouched(grid_and_source):
    grid, source, names = grid_and_source
    assert [p.name for p in reusable(grid, source)] == [names["rl_flat"], names["tl_incline"]]
    assert reuse_stages(grid, source) == [names["rl_flat"], names["tl_incline"]]
    taken = grid.out / "stages" / names["rl_flat"]
    assert (taken / "checkpoints" / "best.pt").read_bytes() == b"weights"
    original = source / "stages" / names["rl_flat"] / "result.json"
    assert (taken / "result.json").stat().st_ino == original.stat().st_ino  # a hard link
    atomic_write_text(taken / "result.json", '{"scored": true}')  # as the grid writes scores
    assert json.loads(original.read_text()) == {"stage": "rl_flat"}
    assert reusable(grid, source) == []  # taken once
    assert sorted(p.name for p in (grid.out / "stages").iterdir()) == sorted(
        [names["rl_flat"], names["tl_incline"]])


def test_a_bad_source_is_refused(grid_and_source, tmp_path):
    grid, _, _ = grid_and_source
    with pytest.raises(ConfigError, match="not an experiment directory"):
        reusable(grid, tmp_path / "nothing")
    (grid.out / "stages").mkdir(parents=True)
    with pytest.raises(ConfigError, match="--out itself"):
        reusable(grid, grid.out)
    published = tmp_path / "results"  # plaid publish's copy: results, no checkpoints
    run = published / "stages" / grid.jobs[0].dir.name
    run.mkdir(parents=True)
    (run / "result.json").write_text("{}")
    with pytest.raises(ConfigError, match="no checkpoints"):
        reusable(grid, published)


def test_the_plan_says_which_stages_it_would_take(grid_and_source, capsys):
    grid, source, names = grid_and_source
    assert main(["experiment", "compare", "--seeds", "0", "--out", str(grid.out), "--plan",
                 "--reuse", str(source)]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    states = {(line["method"], line["stage"]): line["state"] for line in lines}
    assert states[("plaid", "rl_flat")] == states[("parallel", "rl_flat")] == "reuse"
    assert states[("tl-only", "tl_incline")] == "reuse"
    assert states[("plaid", "distill_incline")] == "run"
    assert not (grid.out / "stages").exists()  # the plan writes nothing
