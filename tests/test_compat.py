"""plaid.compat: what an older plaid wrote, or a user wrote the old way, reads as it meant.

The env's training-only fields moved into ``env.training``; a config that names them the old way
(a saved run's config, an experiment's stage overrides, ``--set``) computes what the same config
named the new way computes, and one that names a field both ways is refused."""

import pytest

from plaid.compat import (ENV_FIELDS_MOVED, MovedFieldError, move_fields, moved_path,
                          upgrade_train_config)
from plaid.config import ConfigError, apply_overrides, differences, from_dict, to_dict
from plaid.experiment.config import load_experiment
from plaid.experiment.grid import build_grid
from plaid.task.levels import CurriculumConfig
from plaid.task.reward import RewardWeights
from plaid.task.shaping import TrainingShaping
from plaid.train.config import TrainConfig

OLD_ENV = {"stall_seconds": 2.0, "curriculum": {"enabled": True},
           "train_terrains": {"incline": {"ramp_length": [6, 10]}},
           "reward": {"target_speed": 1.2, "train_weights": {"velocity": 0.4, "pose": 0.25},
                      "foothold": 0.25},
           "substeps": 12}
NEW_ENV = {"substeps": 12, "reward": {"target_speed": 1.2},
           "training": {"stall_seconds": 2.0, "curriculum": {"enabled": True},
                        "terrains": {"incline": {"ramp_length": [6, 10]}},
                        "reward_weights": {"velocity": 0.4, "pose": 0.25}, "foothold": 0.25}}


def test_move_fields_by_hand_and_without_changing_its_input():
    before = repr(OLD_ENV)
    assert move_fields(OLD_ENV, ENV_FIELDS_MOVED) == NEW_ENV
    assert repr(OLD_ENV) == before
    assert move_fields(NEW_ENV, ENV_FIELDS_MOVED) == NEW_ENV  # the new way: as it is
    assert move_fields({"reward": {"speed_gate": 0.5}}, ENV_FIELDS_MOVED) == \
        {"reward": {}, "training": {"speed_gate": 0.5}}


def test_a_field_named_both_ways_is_refused_naming_both():
    both = {"stall_seconds": 2.0, "training": {"stall_seconds": 3.0}}
    with pytest.raises(MovedFieldError, match=r"env\.stall_seconds and "
                                              r"env\.training\.stall_seconds are both given"):
        move_fields(both, ENV_FIELDS_MOVED, "env")
    with pytest.raises(ConfigError, match=r"env\.reward\.foothold and env\.training\.foothold"):
        from_dict(TrainConfig, {"env": {"reward": {"foothold": 0.1},
                                        "training": {"foothold": 0.2}}})


def test_moved_path_by_hand():
    assert moved_path(["curriculum", "enabled"], ENV_FIELDS_MOVED) == \
        ["training", "curriculum", "enabled"]
    assert moved_path(["reward", "train_weights"], ENV_FIELDS_MOVED) == \
        ["training", "reward_weights"]
    assert moved_path(["reward", "target_speed"], ENV_FIELDS_MOVED) == ["reward", "target_speed"]


def test_a_config_named_the_old_way_is_the_same_config():
    old, new = from_dict(TrainConfig, {"env": OLD_ENV}), from_dict(TrainConfig, {"env": NEW_ENV})
    assert old == new
    assert new.env.training == TrainingShaping(
        stall_seconds=2.0, curriculum=CurriculumConfig(enabled=True),
        terrains={"incline": {"ramp_length": [6, 10]}},
        reward_weights=RewardWeights(velocity=0.4, pose=0.25), foothold=0.25)
    # --set and an experiment's stage overrides, the old way and the new
    old_set = apply_overrides(TrainConfig(), ["env.stall_seconds=2.0",
                                              "env.curriculum.enabled=true",
                                              "env.reward.foothold=0.25"])
    new_set = apply_overrides(TrainConfig(), ["env.training.stall_seconds=2.0",
                                              "env.training.curriculum.enabled=true",
                                              "env.training.foothold=0.25"])
    assert old_set == new_set and new_set.env.training.curriculum.enabled


def test_a_saved_run_config_of_the_old_layout_upgrades_to_todays():
    config = from_dict(TrainConfig, {"env": NEW_ENV})
    saved = to_dict(config)
    shaping = saved["env"].pop("training")
    saved["env"].update(stall_seconds=shaping["stall_seconds"],
                        stall_distance=shaping["stall_distance"],
                        sink_depth=shaping["sink_depth"], curriculum=shaping["curriculum"],
                        train_terrains=shaping["terrains"])
    saved["env"]["reward"].update(speed_gate=shaping["speed_gate"],
                                  train_weights=shaping["reward_weights"],
                                  foothold=shaping["foothold"])
    assert differences(upgrade_train_config(saved), to_dict(config)) == []
    assert from_dict(TrainConfig, upgrade_train_config(saved)) == config


OLD_STAGES = """
tasks: [flat, incline]
first: {steps: 8192}
transfer: {steps: 8192}
distill: {steps: 8192}
stages:
  tl_incline:
    env.stall_seconds: 2.0
    env.curriculum.enabled: true
    env.reward.train_weights: {velocity: 0.4, pose: 0.25}
train:
  num_envs: 8
  env:
    train_terrains:
      incline: {ramp_length: [6, 10]}
"""
NEW_STAGES = """
tasks: [flat, incline]
first: {steps: 8192}
transfer: {steps: 8192}
distill: {steps: 8192}
stages:
  tl_incline:
    env.training:
      stall_seconds: 2.0
      curriculum: {enabled: true}
      reward_weights: {velocity: 0.4, pose: 0.25}
train:
  num_envs: 8
  env:
    training:
      terrains:
        incline: {ramp_length: [6, 10]}
"""


def test_an_experiment_written_the_old_way_plans_the_same_stages(tmp_path):
    keys = {}
    for name, text in (("old", OLD_STAGES), ("new", NEW_STAGES)):
        path = tmp_path / f"{name}.yaml"
        path.write_text(text)
        grid = build_grid(load_experiment(path), tmp_path / name)
        keys[name] = {job.stage.name: job.key for job in grid.chains["plaid"][0]}
        incline = next(j for j in grid.chains["plaid"][0] if j.stage.name == "tl_incline")
        assert incline.config.env.training.stall_seconds == 2.0
        assert incline.config.env.training.terrains == {"incline": {"ramp_length": [6, 10]}}
    assert keys["old"] == keys["new"] and len(keys["new"]) == 3


def test_an_env_state_of_an_older_plaid_restores_the_same_env():
    # older plaids saved the terrain of each env's current profile as "kinds"
    import numpy as np

    from plaid.envs.config import EnvConfig
    from plaid.envs.vector import BipedVectorEnv

    config = EnvConfig(terrain="steps", action_mode="residual", episode_seconds=1.0)
    env = BipedVectorEnv(2, config, num_threads=1, seed=3)
    env.reset(seed=3)
    zeros = np.zeros((2, 11))
    obs, *_ = env.step(zeros)
    state = env.get_state()
    want = env.step(zeros)[0]
    old = {("kinds" if k == "profile_terrains" else k): v for k, v in state.items()}
    for saved in (state, old):
        other = BipedVectorEnv(2, config, num_threads=1, seed=99)
        other.reset(seed=99)
        np.testing.assert_array_equal(other.set_state(saved), obs)
        assert [p.terrain for p in other.profiles] == ["steps", "steps"]
        np.testing.assert_array_equal(other.step(zeros)[0], want)
