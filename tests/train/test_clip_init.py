"""A fresh policy started at the clip: the clip's actions by hand, the fit, and the trainer's
use of it (absolute actions)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from plaid.algos.ppo import PPOConfig
from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.networks import NetConfig, build_policy, build_value
from plaid.train.clip_init import fit_to_clip, gather
from plaid.train.runner import CLIP_FIT, TrainConfig, Trainer

ABSOLUTE = EnvConfig(action_mode="absolute", episode_seconds=2.0)
NET = NetConfig(hidden=(32, 32))

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_reference_actions_target_the_clips_pose_by_hand():
    env = BipedVectorEnv(3, ABSOLUTE, seed=0, num_threads=1)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros((3, 11)))
    ref, _, _ = env._gait_table.lookup(env.phase())
    low, high = env.index.joint_range[:, 0], env.index.joint_range[:, 1]
    by_hand = np.clip((ref - (low + high) / 2) / ((high - low) / 2), -1, 1)
    actions = env.reference_actions()
    np.testing.assert_allclose(actions, by_hand)
    # acting with them targets the clip's pose itself (where the pose is inside the range)
    np.testing.assert_allclose(env._targets(actions), np.clip(ref, low, high), atol=1e-12)
    residual = BipedVectorEnv(3, dataclasses.replace(ABSOLUTE, action_mode="residual"), seed=0,
                              num_threads=1)
    residual.reset(seed=0)
    np.testing.assert_array_equal(residual.reference_actions(), np.zeros((3, 11)))


def test_gather_pairs_each_observation_with_the_clips_action_at_it():
    env = BipedVectorEnv(4, ABSOLUTE, seed=0, num_threads=1)
    x, y = gather(env, steps=30, seed=1)
    assert x.shape == (32, 104) and y.shape == (32, 11)  # ceil(30 / 4) = 8 steps of 4 envs
    assert np.abs(y).max() <= 1.0
    x2, y2 = gather(BipedVectorEnv(4, ABSOLUTE, seed=0, num_threads=1), steps=30, seed=1)
    np.testing.assert_array_equal(x, x2)
    np.testing.assert_array_equal(y, y2)


def test_fit_to_clip_brings_the_mean_to_the_clip_and_leaves_log_std():
    torch.manual_seed(0)
    policy, value = build_policy(NET), build_value(NET)
    log_std = policy.log_std.detach().clone()
    env = BipedVectorEnv(8, ABSOLUTE, seed=0, num_threads=1)
    stats = fit_to_clip(policy, value, env, steps=1024, epochs=20, seed=0)
    assert stats["clip_fit_samples"] == 1024
    assert stats["clip_fit_after"] < 0.1 * stats["clip_fit_before"]
    assert torch.equal(policy.log_std, log_std)
    assert float(value.normalizer.count[0]) == float(policy.normalizer.count[0]) == 1024
    # on states it was not fitted on, the mean is near the clip's actions too
    held_out = BipedVectorEnv(8, ABSOLUTE, seed=0, num_threads=1)
    x, y = gather(held_out, steps=256, seed=99)
    with torch.no_grad():
        error = float(((policy(torch.from_numpy(x)) - torch.from_numpy(y)) ** 2).mean())
    assert error < 0.2 * stats["clip_fit_before"]


def test_the_trainer_fits_a_fresh_policy_and_records_it(tmp_path):
    config = TrainConfig(task="flat", num_envs=4, total_steps=64, env=ABSOLUTE, net=NET,
                         ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64),
                         eval_every=0, eval_episodes=1, eval_seconds=0.5, torch_threads=1,
                         physics_threads=1, clip_init_steps=512, clip_init_epochs=10)
    trainer = Trainer(config, tmp_path / "run")
    fit = json.loads((tmp_path / "run" / CLIP_FIT).read_text())
    assert fit["clip_fit_after"] < 0.5 * fit["clip_fit_before"]
    obs = trainer.obs  # the env was reset after the fit: the run starts from seed 0's starts
    fresh = BipedVectorEnv(4, config.env_config, seed=0, num_threads=1)
    np.testing.assert_array_equal(obs, fresh.reset(seed=0)[0])
    with torch.no_grad():
        mean = trainer.algo.policy(torch.from_numpy(np.asarray(obs, np.float32))).numpy()
    target = trainer.env.reference_actions()
    assert np.mean((mean - target) ** 2) < 0.5 * fit["clip_fit_before"]
    summary = trainer.run(progress=False)
    assert summary["clip_fit_after"] == fit["clip_fit_after"]
    # the same seed fits the same policy
    again = Trainer(config, tmp_path / "again")
    for p, q in zip(Trainer(config, tmp_path / "third").algo.policy.parameters(),
                    again.algo.policy.parameters()):
        assert torch.equal(p, q)


@pytest.mark.parametrize("fields, match", [
    (dict(clip_init_steps=-1), "clip_init_steps"),
    (dict(clip_init_steps=64, clip_init_epochs=0), "clip_init_epochs"),
    (dict(clip_init_steps=64, init="runs/flat"), "fresh policy"),
])
def test_clip_init_config_errors(fields, match):
    with pytest.raises(ValueError, match=match):
        TrainConfig(**fields)
