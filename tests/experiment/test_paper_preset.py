"""The `paper` preset (issue 12): the paper's learner (positive-TD) for every RL stage, absolute
PD-target actions and the released code's reward, loaded through the project's own loader."""

import pytest

from plaid.config import differences, to_dict
from plaid.experiment.config import METHODS, load_experiment, presets
from plaid.experiment.grid import build_grid
from plaid.experiment.plan import chain_jobs
from plaid.train.config import TrainConfig

# The released code's reward (TerrainRLSim's cScenarioExpImitate::CalcReward, DeepMimic-style):
# 0.5 exp(-2 e_pose) + 0.05 exp(-0.005 e_vel) + 0.15 exp(-40 e_end_effector)
# + 0.1 exp(-10 e_root_height) + 0.2 exp(-1 |dv_com|^2), no torque term; in plaid's fields
CODE_WEIGHTS = {"pose": 0.5, "joint_velocity": 0.05, "velocity": 0.2, "end_effector": 0.15,
                "root_height": 0.1, "torque": 0.0}
CODE_SCALES = {"pose": 2.0, "joint_velocity": 0.005, "velocity": 1.0, "end_effector": 40.0,
               "root_height": 10.0}

STAGES = ["rl_flat", "tl_incline", "distill_incline", "tl_steps", "distill_steps", "tl_slopes",
          "distill_slopes", "tl_gaps", "distill_gaps"]


@pytest.fixture(scope="module")
def paper():
    return load_experiment("paper")


@pytest.fixture
def jobs(paper, tmp_path):
    return chain_jobs("plaid", 0, paper, tmp_path)


def test_paper_is_a_preset_over_the_five_tasks(paper):
    assert "paper" in presets()
    assert paper.tasks == ("flat", "incline", "steps", "slopes", "gaps")
    assert paper.methods == ("plaid",) and paper.seeds == (0,)
    assert paper.blind_tasks == ("flat", "incline")  # the paper's blind nets


def test_the_stage_plan(jobs):
    assert [j.stage.name for j in jobs] == STAGES
    assert [j.stage.name for j in jobs if j.final] == ["distill_gaps"]
    assert [j.config.net.kind for j in jobs[:4]] == ["blind", "blind", "sighted", "sighted"]


def test_the_baselines_plan_with_ptd_too(paper, tmp_path):
    # `plaid experiment paper --methods ...`: every RL stage of every method learns by PTD
    grid = build_grid(paper, tmp_path, METHODS, [0, 1])
    kinds = {j.stage.role for j in grid.jobs}
    assert kinds == {"rl", "tl", "multitask", "distill"}
    for job in grid.jobs:
        assert job.config.algo == ("distill" if job.stage.role == "distill" else "ptd")


def test_every_rl_stage_uses_ptd_and_every_stage_absolute_actions(jobs):
    for job in jobs:
        c = job.config
        assert c.algo == ("distill" if job.stage.role == "distill" else "ptd"), job.stage.name
        # the distillations too: their experts' actions are absolute PD targets
        assert c.env.action_mode == "absolute", job.stage.name
        # the paper had neither a terrain curriculum nor a stall termination
        assert not c.env.training.curriculum.enabled, job.stage.name
        assert c.env.training.stall_seconds == 0.0, job.stage.name


def test_every_stage_has_the_released_codes_reward(jobs):
    for job in jobs:
        reward = job.config.env.reward
        assert to_dict(reward.weights) == pytest.approx(CODE_WEIGHTS), job.stage.name
        scales = to_dict(reward.scales)
        assert {k: scales[k] for k in CODE_SCALES} == pytest.approx(CODE_SCALES), job.stage.name
        # plaid's one change to it: the speed gate, for training only
        assert job.config.env.training.speed_gate == 0.5 and reward.target_speed == 1.0
        assert job.config.env.for_evaluation().training.speed_gate == 0.0


def test_the_reward_weights_sum_to_one(paper):
    assert sum(to_dict(paper.train.env.reward.weights).values()) == pytest.approx(1.0, abs=1e-12)
    assert sum(CODE_WEIGHTS.values()) == pytest.approx(1.0, abs=1e-12)


def test_the_env_is_the_trainers_but_for_actions_and_reward(paper):
    # a train.env mapping starts from the trainer's env (15 s episodes): the preset changes
    # the actions, the reward and its speed gate, and nothing else by accident
    changed = differences(to_dict(TrainConfig().env), to_dict(paper.train.env))
    assert "action_mode" in changed
    assert all(k in ("action_mode", "training.speed_gate") or k.startswith("reward.")
               for k in changed), changed
    assert paper.train.env.episode_seconds == TrainConfig().env.episode_seconds


def test_everything_else_is_the_plaid_presets(paper):
    plaid = load_experiment("plaid")
    changed = differences(to_dict(plaid.train), to_dict(paper.train))
    # PPO's settings are unused by a PTD learner; the paper has no stopping rule; its ground
    # is the height field, the terrain's own shape, at the default's finer physics step (the
    # main job's boxes and 12 substeps are its speed)
    assert all(k in ("algo", "env.action_mode", "env.training.terrains",
                     "env.training.speed_gate", "stop_success", "stop_rule", "env.ground",
                     "env.substeps")
               or k.startswith(("env.reward.", "ppo.")) for k in changed), changed
    assert paper.train.stop_success == 0.0
    assert paper.train.env.ground == "heightfield" and plaid.train.env.ground == "boxes"
    assert paper.train.env.substeps == 16 and plaid.train.env.substeps == 12
    # the paper trains on its own terrains: plaid's inclines that end are plaid's
    assert paper.train.env.training.terrains == {} and plaid.train.env.training.terrains
    assert paper.distill == plaid.distill and paper.evaluation == plaid.evaluation
    assert paper.train.distill == plaid.train.distill
    # one per-stage rule: the fresh flat policy starts at the clip (plaid's tl_incline
    # curriculum and stall termination are left out)
    assert paper.stages.pop("rl_flat") == {"clip_init_steps": 32768}
    # plaid's rl_flat budget is one evaluation long, so its scoring stands for it; the paper's
    # is five times as long and keeps its evaluations
    assert plaid.stages["rl_flat"] == {"eval_episodes": 0, "stop_success": 0}
    # the distillations are the plaid preset's (not evaluated while they train)
    assert paper.stages == {k: {"eval_episodes": 0} for k in plaid.stages
                            if k.startswith("distill_")}
    assert all(plaid.stages[k]["eval_episodes"] == 0 for k in paper.stages)


def test_the_budgets_are_whole_ptd_updates_and_fit_an_hour(paper, jobs):
    ptd = paper.train.ptd
    update = paper.train.num_envs * ptd.steps_per_update  # 1,024 env steps
    assert paper.first.steps == 2_048_000 and paper.transfer.steps == 1_638_400
    assert paper.multitask.steps == paper.transfer.steps
    for steps in (paper.first.steps, paper.transfer.steps, paper.train.eval_every):
        assert steps % update == 0
    rl_steps = sum(j.config.total_steps for j in jobs if j.config.algo == "ptd")
    assert rl_steps == 2_048_000 + 4 * 1_638_400
    # the preset's estimate: about 3.6k env steps/s with evaluations and scoring, plus about
    # 14 minutes for the four distillations and the final scoring
    assert rl_steps / 3600 / 60 + 14 <= 60
