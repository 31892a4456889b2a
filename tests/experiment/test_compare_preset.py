"""The `compare` preset, the paper's experiment: PLAiD's stages are the main job's, and each
baseline's stage takes the main job's recipe for the same skill (docs/DECISIONS.md, "The paper's
experiment, fairly")."""

from __future__ import annotations

import pytest

from plaid.experiment.config import METHODS, load_experiment, presets
from plaid.experiment.plan import chain_jobs

from .test_plan import MAIN_JOB_KEYS

NEW_SKILLS = ("incline", "steps", "slopes", "gaps")


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    config = load_experiment("compare")
    out = tmp_path_factory.mktemp("compare")
    return {m: {j.stage.name: j for j in chain_jobs(m, 0, config, out)} for m in METHODS}


def test_it_is_the_paper_s_five_methods_over_the_five_skills_on_five_seeds():
    config = load_experiment("compare")
    assert config.methods == METHODS and config.seeds == (0, 1, 2, 3, 4)
    assert config.tasks == ("flat", "incline", "steps", "slopes", "gaps")
    assert "compare-small" in presets()


def test_plaid_s_stages_are_the_main_job_s(jobs):
    assert {name: j.key for name, j in jobs["plaid"].items()} == MAIN_JOB_KEYS
    for method in METHODS:  # every method starts from the same flat expert
        assert jobs[method]["rl_flat"].key == MAIN_JOB_KEYS["rl_flat"]
    assert jobs["tl-only"]["tl_incline"].key == MAIN_JOB_KEYS["tl_incline"]


def test_each_new_skill_gets_equal_env_steps_and_the_same_shaping(jobs):
    plaid = jobs["plaid"]
    for task in NEW_SKILLS:
        tl, distill = plaid[f"tl_{task}"].config, plaid[f"distill_{task}"].config
        multi = jobs["multitasker"][f"multi_{task}"].config
        scratch = jobs["parallel"][f"rl_{task}"].config
        assert multi.total_steps == tl.total_steps + distill.total_steps
        assert scratch.total_steps == tl.total_steps
        assert jobs["tl-only"][f"tl_{task}"].config.total_steps == tl.total_steps
        for other in (multi, scratch, jobs["tl-only"][f"tl_{task}"].config):
            assert other.env.training == tl.env.training
            assert other.success_fraction == tl.success_fraction
            assert other.ppo.policy_average == tl.ppo.policy_average
    assert jobs["multitasker"]["multi_gaps"].config.init_min_std == 0.33
    assert jobs["multitasker"]["multi_gaps"].config.tasks == ("flat", "incline", "steps",
                                                              "slopes", "gaps")


def test_the_one_distillation_of_parallel_and_tl_only_is_plaid_s_last(jobs):
    last = jobs["plaid"]["distill_gaps"].config
    for method in ("parallel", "tl-only-distill"):
        one = jobs[method]["distill_all"].config
        assert one.total_steps == last.total_steps and one.distill == last.distill
        assert one.task_weights == last.task_weights and one.env_tasks() == last.env_tasks()


def test_one_method_of_it_runs_alone_with_the_same_stages(jobs, tmp_path):
    # the preset's overrides of the other methods' stages are not typos under --methods
    from plaid.experiment.grid import build_grid

    grid = build_grid(load_experiment("compare"), tmp_path, methods=["tl-only"], seeds=[0])
    assert grid.methods == ("tl-only",)
    assert ({j.stage.name: j.key for j in grid.chains["tl-only"][0]}
            == {name: j.key for name, j in jobs["tl-only"].items()})
