"""benchmarks/scoring.py --stages: an experiment's stages scored stage by stage and in one pass."""

import json

import pytest

from plaid.config import from_dict
from plaid.experiment.config import ExperimentConfig
from plaid.experiment.grid import build_grid
from plaid.experiment.scheduler import run_grid

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_one_pass_over_a_real_experiments_stages_gives_its_stored_numbers(
        tmp_path, benchmark_script):
    config = from_dict(ExperimentConfig, {
        "tasks": ["flat", "incline"], "first": {"steps": 128}, "transfer": {"steps": 128},
        "distill": {"steps": 128},
        "train": {"num_envs": 4, "torch_threads": 1, "physics_threads": 1, "eval_every": 0,
                  "ppo": {"num_steps": 16, "epochs": 1, "minibatch_size": 64},
                  "distill": {"num_steps": 16, "epochs": 1, "minibatch_size": 32,
                              "anneal_updates": 2, "dataset_size": 1000},
                  "net": {"hidden": [32, 32]}},
        "evaluation": {"episodes": 2, "final_episodes": 3, "seconds": 0.5,
                       "intermediate": "experts"}})
    assert run_grid(build_grid(config, tmp_path, ["plaid"], [0]), progress=False,
                    log=lambda _: None).ok
    scoring = benchmark_script("scoring")
    stages = scoring.scored_stages(tmp_path)
    # the experts on their own task (2 episodes), the final policy on all three (3 each)
    assert [(d.name.split("-")[0], tasks, n) for d, tasks, n in stages] == [
        ("rl_flat", ["flat"], 2), ("tl_incline", ["incline"], 2),
        ("distill_incline", ["flat", "incline", "mixed"], 3)]
    out = scoring.stages_together(tmp_path)
    assert out["episodes"] == 2 + 2 + 9
    assert out["same_results"] and out["same_as_stored"]
    assert len(out["one_pass_shares"]) == 3 and out["speedup"] > 0
    json.dumps(out)  # one JSON line
