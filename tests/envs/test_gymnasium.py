"""The vector env under Gymnasium's conventions: partial resets, reset errors, autoreset
metadata, wrappers, closing, and make_vec."""

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.physics.biped import NUM_JOINTS


def test_a_reset_mask_resets_those_envs_alone_as_a_full_seeded_reset_would():
    env = BipedVectorEnv(3, EnvConfig(terrain="steps"), seed=0)
    env.reset(seed=3)
    heights = env.bank.heights.copy()
    for _ in range(5):
        env.step(env.reference_actions())
    state = env.physics.state.copy()
    obs, info = env.reset(seed=5, options={"reset_mask": np.array([False, True, False])})
    assert info == {} and env._steps.tolist() == [5, 0, 5]
    np.testing.assert_array_equal(env.physics.state[[0, 2]], state[[0, 2]])  # untouched
    np.testing.assert_array_equal(env.bank.heights[[0, 2]], heights[[0, 2]])
    full = BipedVectorEnv(3, EnvConfig(terrain="steps"), seed=0)
    full_obs, _ = full.reset(seed=5)
    # env 1's child of seed 5
    np.testing.assert_array_equal(env.bank.heights[1], full.bank.heights[1])
    np.testing.assert_array_equal(obs[1], full_obs[1])
    assert not np.array_equal(env.bank.heights[1], heights[1])


@pytest.mark.parametrize("call, error, match", [
    (dict(options={"mask": True}), ValueError, r"\['mask'\].*'reset_mask'"),
    (dict(options={"reset_mask": np.array([1, 0])}), ValueError, r"boolean array of shape \(2,\)"),
    (dict(options={"reset_mask": np.array([True])}), ValueError, r"shape \(2,\)"),
    (dict(seed=[0, 1]), TypeError, "seed must be an int"),
    (dict(seed=1.5), TypeError, "seed must be an int"),
])
def test_bad_reset_arguments_are_clear_errors(call, error, match):
    with pytest.raises(error, match=match):
        BipedVectorEnv(2, seed=0).reset(**call)


def test_the_autoreset_mode_in_metadata_is_the_one_it_follows():
    assert BipedVectorEnv(1).metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert BipedVectorEnv(1, autoreset=False).metadata["autoreset_mode"] == \
        AutoresetMode.DISABLED
    assert BipedVectorEnv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP  # the class's


def test_gymnasiums_episode_statistics_wrap_it_and_count_what_the_env_counts():
    from gymnasium.wrappers.vector import RecordEpisodeStatistics

    env = RecordEpisodeStatistics(BipedVectorEnv(2, EnvConfig(episode_seconds=0.5), seed=0))
    env.reset(seed=0)
    total = np.zeros(2)
    for _ in range(15):  # 0.5 s at 30 Hz
        _, reward, _, truncated, info = env.step(env.unwrapped.reference_actions())
        total += reward
    assert truncated.all() and info["_episode"].all()
    assert info["episode"]["l"].tolist() == [15, 15]
    np.testing.assert_allclose(info["episode"]["r"], total, rtol=1e-6)
    np.testing.assert_allclose(info["ended_episode"]["r"], total, rtol=1e-12)


def test_a_closed_env_says_so():
    env = BipedVectorEnv(1, seed=0)
    env.reset(seed=0)
    env.close()
    env.close()  # twice is fine
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.zeros((1, NUM_JOINTS)))
    with pytest.raises(RuntimeError, match="closed"):
        env.reset(seed=0)


def test_make_vec_builds_one_batch_of_the_registered_terrain():
    import gymnasium as gym

    import plaid  # noqa: F401  (registers the ids)

    env = gym.make_vec("plaid/Biped-gaps-v0", num_envs=3, seed=0)
    assert isinstance(env, BipedVectorEnv) and env.num_envs == 3
    assert env.terrains == ("gaps",) * 3
    assert env.config.max_episode_steps == 3000  # the spec's 100 s
    short = gym.make_vec("plaid/Biped-flat-v0", num_envs=2, max_episode_steps=6,
                         action_mode="residual")
    assert short.config.max_episode_steps == 6 and short.config.action_mode == "residual"
