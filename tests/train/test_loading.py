"""Loading networks and policies from runs and checkpoints (``plaid.train.loading``): an init
or expert whose observations or actions mean something else in the run is refused."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from plaid.algos.ppo import PPOConfig
from plaid.config import to_dict
from plaid.motion.reference import GaitConfig
from plaid.networks import BlindNet, GaussianPolicy, NetConfig, ValueFunction, build_policy, \
    build_value
from plaid.train import loading, runner
from plaid.train.checkpoint import CheckpointError, save_checkpoint
from plaid.train.loading import load_networks, load_policy_module, meaning_differences
from plaid.train.runner import TrainConfig, Trainer, make_algorithm

pytestmark = pytest.mark.usefixtures("one_torch_thread")

NET = NetConfig(hidden=(32, 32))
RUN = TrainConfig(task="flat", num_envs=4, total_steps=64, net=NET, eval_episodes=0,
                  ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64),
                  torch_threads=1, physics_threads=1)


def write_checkpoint(path, config: TrainConfig, policy=None, value=None):
    """A checkpoint of fresh networks (``config.net``'s unless given) trained with ``config``."""
    policy = build_policy(config.net) if policy is None else policy
    value = build_value(config.net) if value is None else value
    return save_checkpoint(path, {
        "kind": "best", "policy_spec": policy.spec(), "value_spec": value.spec(),
        "algo": {"policy": policy.state_dict(), "value": value.state_dict()},
        "trainer": {"config": to_dict(config)}})


def distill(run: TrainConfig, expert) -> TrainConfig:
    return dataclasses.replace(run, algo="distill", experts={"flat": str(expert)},
                               net=dataclasses.replace(NET, kind="sighted"))


def test_the_runner_still_exports_the_loading_functions():
    # README and docs import them from the runner
    for name in ("load_networks", "load_policy_module", "load_policy"):
        assert getattr(runner, name) is getattr(loading, name)


MISMATCHES = [  # (field, the checkpoint's env, the run's env, the values named)
    ("env.action_mode", dataclasses.replace(RUN.env, action_mode="absolute"), RUN.env,
     ("'absolute'", "'residual'")),
    ("env.residual_scale", dataclasses.replace(RUN.env, residual_scale=0.25), RUN.env,
     ("0.25", "0.5")),
    ("env.gait.period", dataclasses.replace(RUN.env, gait=GaitConfig(period=1.25)), RUN.env,
     ("1.25", "1.1")),
    ("env.gait.speed", RUN.env, dataclasses.replace(RUN.env, gait=GaitConfig(speed=1.2)),
     ("1.0", "1.2")),
    ("env.control_hz", dataclasses.replace(RUN.env, control_hz=25.0), RUN.env,
     ("25.0", "30.0")),
]


@pytest.mark.parametrize("field, trained, here, values", MISMATCHES,
                         ids=[m[0] for m in MISMATCHES])
def test_an_init_trained_on_other_observations_or_actions_is_refused(field, trained, here,
                                                                      values, tmp_path):
    init = write_checkpoint(tmp_path / "init.pt", dataclasses.replace(RUN, env=trained))
    with pytest.raises(CheckpointError) as err:
        Trainer(dataclasses.replace(RUN, env=here, init=str(init)), tmp_path / "run")
    message = str(err.value)
    assert str(init) in message and f"{field} is {values[0]} there and {values[1]} in this run" \
        in message
    assert not (tmp_path / "run" / "config.yaml").exists()


@pytest.mark.parametrize("field, trained, here, values", MISMATCHES,
                         ids=[m[0] for m in MISMATCHES])
def test_an_expert_trained_on_other_observations_or_actions_is_refused(field, trained, here,
                                                                       values, tmp_path):
    expert = write_checkpoint(tmp_path / "expert.pt", dataclasses.replace(RUN, env=trained))
    config = distill(dataclasses.replace(RUN, env=here), expert)
    with pytest.raises(CheckpointError, match=f"{field} is {values[0]} there"):
        make_algorithm(config, build_policy(config.net), build_value(config.net))


def test_a_net_of_another_observation_layout_is_refused_as_init_and_as_expert(tmp_path):
    policy = GaussianPolicy(BlindNet(50, 11, (32, 32)), 50, 11)  # an older, shorter layout
    value = ValueFunction(BlindNet(50, 1, (32, 32)), 50)
    path = write_checkpoint(tmp_path / "short.pt", RUN, policy, value)
    message = "policy_spec.obs_dim is 50 there and 54 in this run"
    with pytest.raises(CheckpointError, match=message):
        Trainer(dataclasses.replace(RUN, init=str(path)), tmp_path / "run")
    config = distill(RUN, path)
    with pytest.raises(CheckpointError, match="value_spec.obs_dim is 50 there"):
        make_algorithm(config, build_policy(config.net), build_value(config.net))
    load_networks(path)  # without a run to load it into, nothing is compared


def test_another_terrain_reward_shaping_and_physics_load_and_a_blind_init_turns_sighted(
        tmp_path):
    trained = dataclasses.replace(
        RUN, task="incline", env=dataclasses.replace(
            RUN.env, terrain="incline", terrain_params={"angle_deg": [10, 15]}, substeps=12,
            ground="boxes", episode_seconds=10.0, max_joint_speed=150.0,
            reward=dataclasses.replace(RUN.env.reward, target_speed=1.2),
            training=dataclasses.replace(
                RUN.env.training, terrains={"incline": {"ramp_length": [6, 10]}},
                stall_seconds=2.0, sink_depth=0.1, reward_weights={"velocity": 0.4},
                curriculum=dataclasses.replace(RUN.env.training.curriculum, enabled=True)),
            random_start_phase=False))
    init = write_checkpoint(tmp_path / "init.pt", trained)
    sighted = dataclasses.replace(RUN, init=str(init), net=dataclasses.replace(NET, kind="sighted"))
    assert Trainer(sighted, tmp_path / "run").algo.policy.kind == "sighted"
    config = distill(RUN, init)
    make_algorithm(config, build_policy(config.net), build_value(config.net))
    absolute = dataclasses.replace(RUN.env, action_mode="absolute", residual_scale=0.25)
    assert meaning_differences(to_dict(dataclasses.replace(RUN, env=absolute)),
                               dataclasses.replace(absolute, residual_scale=0.5)) == []


def test_a_saved_config_without_a_field_has_its_default():
    saved = to_dict(RUN)
    del saved["env"]["control_hz"], saved["env"]["gait"]["period"]
    assert meaning_differences(saved, RUN.env) == []
    assert meaning_differences(saved, dataclasses.replace(RUN.env, control_hz=60.0)) == [
        ("env.control_hz", 30.0, 60.0)]


@pytest.mark.parametrize("preset", ["plaid", "paper", "compare", "quick"])
def test_every_preset_chain_loads_its_inits_and_experts(preset, tmp_path):
    from plaid.experiment.config import METHODS, load_experiment
    from plaid.experiment.plan import chain_jobs

    config = load_experiment(preset)
    pairs = 0
    for method in METHODS:
        jobs = {job.stage.name: job for job in chain_jobs(method, 0, config, tmp_path)}
        for job in jobs.values():
            sources = [job.stage.init] * bool(job.stage.init) + [s for _, s in job.stage.experts]
            for source in sources:
                trained = to_dict(jobs[source].config)
                assert meaning_differences(trained, job.config.env) == [], (method, job.label)
                pairs += 1
    assert pairs > 10


def test_plaid_train_refuses_an_init_of_another_action_mode_before_it_moves_a_run(tmp_path,
                                                                                  capsys):
    from plaid.cli import main

    init = write_checkpoint(tmp_path / "init.pt", dataclasses.replace(
        RUN, env=dataclasses.replace(RUN.env, action_mode="absolute")))
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.yaml").write_text("task: flat\n")
    assert main(["train", "--out", str(out), "--force", "--init", str(init), "--set",
                 "num_envs=4", "--no-progress"]) == 2
    assert "env.action_mode is 'absolute' there" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["init.pt", "run"]


def test_a_policy_saved_before_eval_terrains_reads_back_with_fixed_terrains(tmp_path):
    path = write_checkpoint(tmp_path / "old.pt", RUN)  # eval_terrains is "fresh" by default
    data = torch.load(path, weights_only=True)
    del data["trainer"]["config"]["eval_terrains"]
    torch.save(data, path)
    _, config = load_policy_module(path)
    assert config.eval_terrains == "fixed"  # what it trained with, as a resume reads it
    _, config = load_policy_module(write_checkpoint(tmp_path / "new.pt", RUN))
    assert config.eval_terrains == "fresh"
