"""The registered single envs."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import plaid  # noqa: F401  (registers the ids)
from plaid.physics.terrain import PAPER_TERRAINS


@pytest.mark.parametrize("terrain", PAPER_TERRAINS)
def test_registered_envs_pass_the_gymnasium_checker(terrain):
    env = gym.make(f"plaid/Biped-{terrain}-v0")
    assert env.unwrapped.config.terrain == terrain
    check_env(env.unwrapped, skip_render_check=True)


def test_seeded_resets_repeat_and_episodes_end_with_their_last_state():
    env = gym.make("plaid/Biped-steps-v0", episode_seconds=0.2)  # 6 control steps
    obs_a, _ = env.reset(seed=4)
    obs_b, _ = env.reset(seed=4)
    np.testing.assert_array_equal(obs_a, obs_b)
    rewards = []
    for t in range(6):
        obs, reward, terminated, truncated, info = env.step(np.zeros(11, dtype=np.float32))
        rewards.append(reward)
        if terminated or truncated:
            break
    assert truncated and t == 5
    assert 0.0 <= min(rewards) and max(rewards) <= 1.0
    assert {"pose", "velocity", "torque", "fallen", "physics_error"} <= set(info)
    assert obs.shape == (104,) and np.isfinite(obs).all()


def test_wrong_action_shape_is_a_clear_error():
    env = gym.make("plaid/Biped-flat-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(11,\)"):
        env.unwrapped.step(np.zeros(3))
