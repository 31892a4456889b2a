"""plaid.Policy: a trained policy from Python, in the env it was trained in."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import plaid
from plaid.algos.ppo import PPOConfig
from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.networks import NetConfig
from plaid.train.checkpoint import CheckpointError
from plaid.train.evaluate import Evaluator
from plaid.train.runner import TrainConfig, Trainer, load_policy, load_policy_module

pytestmark = pytest.mark.usefixtures("one_torch_thread")

TINY = TrainConfig(  # residual actions, a stall rule and 15 s episodes: TrainConfig's task
    task="steps", num_envs=4, total_steps=4 * 16 * 2,
    ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64),
    net=NetConfig(kind="sighted", hidden=(32, 32)), eval_every=0, eval_episodes=0,
    torch_threads=1, physics_threads=1,
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "tiny"
    Trainer(TINY, out).run(progress=False)
    return out


def test_load_gives_the_checkpoints_policy_and_config(run):
    policy = plaid.Policy.load(run, "latest")
    assert policy.config.env_config == TINY.env_config and policy.config.net == TINY.net
    assert policy.task == "steps" and policy.tasks == ("steps",)
    assert policy.env_config.action_mode == "residual"
    assert "residual" in repr(policy)
    module, _ = load_policy_module(run, "latest")
    obs = np.random.default_rng(0).normal(size=(5, 104)).astype(np.float32)
    with torch.no_grad():
        mean = module(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(policy.predict(obs), mean, rtol=1e-5, atol=1e-6)
    one = policy.predict(obs[2])
    assert one.shape == (11,) and one.dtype == np.float32
    np.testing.assert_array_equal(one, policy(obs[2:3])[0])


def test_bad_observations_and_sources_are_clear_errors(run, tmp_path):
    policy = plaid.Policy.load(run, "latest")
    with pytest.raises(ValueError, match=r"\(104,\) or \(n, 104\)"):
        policy.predict(np.zeros((1, 2, 104)))
    with pytest.raises(CheckpointError):
        plaid.Policy.load(tmp_path / "nothing")


def test_its_env_is_the_measured_one_in_its_action_mode(run):
    policy = plaid.Policy.load(run, "latest")
    env = policy.make_env(max_episode_steps=45)
    assert env.spec.id == "plaid/Biped-steps-v0"
    config = env.unwrapped.config
    assert config.action_mode == "residual" and config.training.stall_seconds == 0.0
    assert config.terrain == "steps" and not config.training.curriculum.enabled
    assert policy.make_env("gaps").unwrapped.config.terrain == "gaps"
    # an episode in it is the episode of a one-env batch of the same config and seed
    obs, _ = env.reset(seed=7)
    ref = BipedVectorEnv(1, policy.env_config.for_evaluation(), seed=7)
    ref_obs, _ = ref.reset(seed=7)
    act, _ = load_policy(run, "latest")
    for _ in range(45):
        np.testing.assert_array_equal(obs, ref_obs[0])
        obs, reward, terminated, truncated, _ = env.step(policy.predict(obs))
        ref_obs, ref_reward, *_ = ref.step(act(ref_obs))
        assert reward == ref_reward[0]
        if terminated or truncated:
            break


def test_its_vector_env_and_evaluation(run):
    policy = plaid.Policy.load(run, "latest")
    vec = policy.make_vector_env(3, "slopes", seed=0, max_episode_steps=30)
    assert isinstance(vec, BipedVectorEnv) and vec.terrains == ("slopes",) * 3
    assert vec.config.action_mode == "residual" and vec.config.max_episode_steps == 30
    act, config = load_policy(run, "latest")
    expected = Evaluator(config.env_config, "steps", 2, 1.0, seed=5)(act)
    assert policy.evaluate(episodes=2, seconds=1.0, seed=5) == expected


def test_the_absolute_default_env_is_another_controller(run):
    # the reason make_env exists: the same actions in EnvConfig()'s absolute mode differ
    policy = plaid.Policy.load(run, "latest")
    absolute = BipedVectorEnv(1, EnvConfig(terrain="steps"), seed=1)
    residual = policy.make_vector_env(1, seed=1)
    obs_a, _ = absolute.reset(seed=1)
    obs_r, _ = residual.reset(seed=1)
    np.testing.assert_array_equal(obs_a, obs_r)  # the same start ...
    action = policy.predict(obs_a)
    assert not np.array_equal(absolute.step(action)[0], residual.step(action)[0])  # ... not step


def test_importing_plaid_leaves_torch_until_a_policy_is_asked_for():
    import subprocess
    import sys

    code = ("import sys, plaid; before = 'torch' in sys.modules; plaid.Policy; "
            "print(before, 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]
    assert "Policy" in plaid.__all__ and isinstance(plaid.Policy, type)
    with pytest.raises(AttributeError, match="no attribute 'policy_x'"):
        plaid.policy_x


def test_its_envs_on_another_terrain_leave_the_tasks_terrain_params(run):
    from plaid.config import apply_overrides

    trained = plaid.Policy.load(run, "latest")
    config = apply_overrides(trained.config, ["env.terrain_params={step_height: [0.2, 0.2]}"])
    policy = plaid.Policy(trained._act, config, run)
    assert policy.make_env().unwrapped.config.terrain_params == {"step_height": [0.2, 0.2]}
    gaps = policy.make_env("gaps").unwrapped.config
    assert gaps.terrain == "gaps" and gaps.terrain_params == {}
    assert policy.make_vector_env(2, "slopes").config.terrain_params == {}
