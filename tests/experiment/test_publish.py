"""plaid publish: an experiment's results as data (summary.json, the stages' results and logs, no
checkpoint), on the hand-written experiment of experiment_dir.py, and the report rebuilt from
them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from plaid.experiment.manifest import load_grid
from plaid.experiment.measures import mean_interval, summary
from plaid.experiment.publish import publish, results_summary
from plaid.experiment.report import write_report
from plaid.experiment.tables import seeds_table

from .experiment_dir import CHAINS, out, stage_dir  # noqa: F401 (out: a fixture)

# experiment_dir.py's scores: success is 1 where a score is at least 0.6, else 0.2; distance is
# 100 x the score; every stage took 2000 env steps and 2.2 minutes (its wall_minutes)
PLAID_SEEDS = {
    "0": {"success": {"flat": 1.0, "incline": 1.0, "mixed": 0.2},
          "distance": {"flat": 99.0, "incline": 77.0, "mixed": 50.0},
          "fall_rate": {"flat": 0.0, "incline": 0.0, "mixed": 0.0},
          "expert_success": {"flat": 1.0, "incline": 1.0},  # rl_flat 0.90, tl_incline 0.70
          "env_steps": 6000, "minutes": 6.6, "cpu": None, "update_dtype": None,
          "commit": None, "resumed": False},
    "1": {"success": {"flat": 1.0, "incline": 0.2, "mixed": 0.2},
          "distance": {"flat": 88.0, "incline": 54.0, "mixed": 40.0},
          "fall_rate": {"flat": 0.0, "incline": 0.0, "mixed": 0.0},
          "expert_success": {"flat": 1.0, "incline": 1.0},  # rl_flat 0.80, tl_incline 0.60
          "env_steps": 6000, "minutes": 6.6, "cpu": None, "update_dtype": None,
          "commit": None, "resumed": False},
}


def without_stages(seeds: dict) -> dict:
    """The per-seed records but their ``stages`` and ``steps_to_learn``, which
    :func:`test_each_stage_s_scores_and_the_steps_to_learn` checks."""
    return {seed: {k: v for k, v in record.items() if k not in ("stages", "steps_to_learn")}
            for seed, record in seeds.items()}


def rounded(value):
    """``value`` with every float rounded to 9 places (100 x 0.77 is 77.00000000000001)."""
    if isinstance(value, dict):
        return {k: rounded(v) for k, v in value.items()}
    return round(value, 9) if isinstance(value, float) else value


def test_the_summary_of_each_finished_chain_by_hand(out: Path) -> None:
    data = results_summary(load_grid(out))
    assert data["tasks"] == ["flat", "incline"]
    assert data["eval_tasks"] == ["flat", "incline", "mixed"]
    plaid = data["methods"]["plaid"]["seeds"]
    assert rounded(without_stages(plaid)) == PLAID_SEEDS
    # the MultiTasker's seed 1 has not finished and the Parallel baseline never started
    assert list(data["methods"]["multitasker"]["seeds"]) == ["0"]
    assert data["methods"]["parallel"]["seeds"] == {}


def test_each_stage_s_scores_and_the_steps_to_learn(out: Path) -> None:
    seed0 = results_summary(load_grid(out))["methods"]["plaid"]["seeds"]["0"]
    assert list(seed0["stages"]) == CHAINS["plaid"]
    # tl_incline's scores of seed 0 in the fixture: 0.60, 0.70, 0.40 on flat, incline, mixed
    assert rounded(seed0["stages"]["tl_incline"]["incline"]) == {
        "success": 1.0, "distance": 70.0, "fall_rate": 0.0, "score": 0.7}
    assert seed0["stages"]["tl_incline"]["mixed"]["success"] == 0.2
    # the fixture's eval.csv has scores, no success column: incline is never "learned"
    assert seed0["steps_to_learn"] == {"incline": None}


def _set_provenance(out: Path, name: str, seed: int, **fields) -> None:
    path = out / stage_dir(name, seed) / "result.json"
    result = json.loads(path.read_text())
    resumed = fields.pop("resumed", False)
    result.update(resumed=resumed, provenance=fields)
    path.write_text(json.dumps(result))


def test_a_chain_says_where_it_ran_and_whether_it_resumed(out: Path) -> None:
    for name in ("rl_flat", "tl_incline", "distill_incline"):
        _set_provenance(out, name, 0, cpu="AMD EPYC", update_dtype="float32", commit="abc")
    _set_provenance(out, "rl_flat", 1, cpu="AMD EPYC", update_dtype="float32", commit="abc")
    _set_provenance(out, "tl_incline", 1, cpu="Intel Xeon", update_dtype="bfloat16",
                    commit="abc", resumed=True)
    seeds = results_summary(load_grid(out), ["plaid"])["methods"]["plaid"]["seeds"]
    assert (seeds["0"]["cpu"], seeds["0"]["update_dtype"], seeds["0"]["commit"]) == \
        ("AMD EPYC", "float32", "abc")
    assert seeds["0"]["resumed"] is False
    # seed 1 moved to another CPU: both are named, and it resumed
    assert seeds["1"]["cpu"] == ["AMD EPYC", "Intel Xeon"]
    assert seeds["1"]["update_dtype"] == ["bfloat16", "float32"]
    assert seeds["1"]["resumed"] is True


def test_published_data_rebuilds_the_same_report_numbers_without_a_checkpoint(
        out: Path, tmp_path_factory) -> None:
    (out / stage_dir("rl_flat", 0) / "checkpoints").mkdir()
    (out / stage_dir("rl_flat", 0) / "checkpoints" / "best.pt").write_bytes(b"weights")
    dest = tmp_path_factory.mktemp("results") / "plaid"
    path = publish(out, dest, ["plaid"])
    assert path == dest / "summary.json"
    seeds = json.loads(path.read_text())["methods"]["plaid"]["seeds"]
    assert rounded(without_stages(seeds)) == PLAID_SEEDS
    assert not list(dest.rglob("*.pt"))
    stage = dest / stage_dir("distill_incline", 0)
    assert sorted(p.name for p in stage.iterdir()) == ["eval.csv", "progress.csv", "result.json"]
    copy = load_grid(dest)
    assert copy.methods == ["plaid"] and copy.seeds == [0, 1]
    assert summary(copy, "plaid") == summary(load_grid(out), "plaid")
    report = write_report(dest).read_text()
    assert "## Seed by seed" in report
    # and again into the same folder: publish may overwrite what it wrote
    assert publish(out, dest, ["plaid"]) == path


def test_publish_writes_only_into_a_new_folder_or_its_own(out: Path, tmp_path_factory) -> None:
    other = tmp_path_factory.mktemp("other")
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="publish did not write"):
        publish(out, other)
    assert (other / "notes.txt").read_text() == "mine" and len(list(other.iterdir())) == 1
    with pytest.raises(ValueError, match="inside the experiment"):
        publish(out, out / "results")


def test_a_stage_directory_outside_the_experiment_is_refused(out: Path, tmp_path_factory
                                                            ) -> None:
    grid = json.loads((out / "grid.json").read_text())
    grid["chains"]["plaid"]["0"][0]["dir"] = "../elsewhere"
    (out / "grid.json").write_text(json.dumps(grid))
    with pytest.raises(ValueError, match="outside the experiment"):
        publish(out, tmp_path_factory.mktemp("results") / "plaid", ["plaid"])


def test_the_mean_interval_and_the_seeds_table_by_hand(out: Path) -> None:
    # mean 2, std 1, t(0.975, 2 dof) = 4.303: 2 -+ 4.303 / sqrt(3)
    low, high = mean_interval([1.0, 2.0, 3.0])
    assert (low, high) == pytest.approx((2 - 4.303 / 3 ** 0.5, 2 + 4.303 / 3 ** 0.5))
    assert mean_interval([0.5]) is None
    # a success's interval stays within [0, 1]: 0.5 -+ 12.706 x 0.566 / 1.414 = 0.5 -+ 5.08
    assert mean_interval([0.1, 0.9], 0.0, 1.0) == (0.0, 1.0)
    half = 12.706 * (0.01 / 2 ** 0.5) / 2 ** 0.5  # within the range: unchanged
    assert mean_interval([0.40, 0.41], 0.0, 1.0) == pytest.approx((0.405 - half, 0.405 + half))
    lines = seeds_table(load_grid(out), "plaid", "distance")
    assert lines[0] == "| plaid (PLAiD) | flat | incline | mixed |"
    assert lines[2] == "| seed 0 | 99.0 | 77.0 | 50.0 |"
    assert lines[3] == "| seed 1 | 88.0 | 54.0 | 40.0 |"
    assert lines[4] == "| mean | 93.5 | 65.5 | 45.0 |"
    # two seeds: t(0.975, 1 dof) = 12.706; flat's std is 11 / sqrt(2)
    half = 12.706 * (11 / 2 ** 0.5) / 2 ** 0.5
    assert lines[5].startswith(f"| 95 % interval | {93.5 - half:.1f} to {93.5 + half:.1f} |")


def test_the_command_prints_the_summary_and_refuses_a_foreign_folder(out: Path,
                                                                     tmp_path_factory) -> None:
    dest = tmp_path_factory.mktemp("results") / "plaid"
    command = [sys.executable, "-m", "plaid.cli", "publish", str(out), "--methods", "plaid"]
    done = subprocess.run(command + ["--dest", str(dest)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(dest / "summary.json")
    foreign = tmp_path_factory.mktemp("foreign")
    (foreign / "x").write_text("x")
    refused = subprocess.run(command + ["--dest", str(foreign)], capture_output=True, text=True)
    assert refused.returncode == 2 and "publish did not write" in refused.stderr
    assert "Traceback" not in refused.stderr
