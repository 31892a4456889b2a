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
    env = gym.make("plaid/Biped-steps-v0", max_episode_steps=6)  # 0.2 s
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


def test_the_spec_has_the_papers_100_s_and_timelimit_truncates():
    from gymnasium.wrappers import TimeLimit

    spec = gym.spec("plaid/Biped-flat-v0")
    assert spec.max_episode_steps == 3000  # 100 s at 30 Hz
    env = gym.make("plaid/Biped-flat-v0")
    assert any(isinstance(w, TimeLimit) for w in _wrappers(env))
    assert env.unwrapped._vec.config.max_episode_steps > 10 ** 9  # the inner limit is off


def _wrappers(env):
    while isinstance(env, gym.Wrapper):
        yield env
        env = env.env


def test_the_truncation_is_timelimits_and_the_next_episode_starts_on_reset():
    env = gym.make("plaid/Biped-flat-v0", max_episode_steps=3)
    env.reset(seed=1)
    action = np.zeros(11, dtype=np.float32)
    ends = [env.step(action)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]
    env.reset()
    assert env.step(action)[2:4] == (False, False)  # TimeLimit counts again from 0


def test_the_unwrapped_env_has_no_time_limit_and_episode_seconds_is_refused():
    from plaid.envs.single import BipedEnv

    env = BipedEnv("flat")
    env.reset(seed=0)
    assert env.config.max_episode_steps > 10 ** 9
    with pytest.raises(ValueError, match="max_episode_steps"):
        gym.make("plaid/Biped-flat-v0", episode_seconds=0.2)


def test_an_ended_episode_stays_as_it_ended_until_reset():
    env = gym.make("plaid/Biped-steps-v0", render_mode="rgb_array").unwrapped
    env.reset(seed=2)
    for _ in range(300):  # no action: the biped falls within a few seconds
        obs, reward, terminated, truncated, info = env.step(np.zeros(11))
        if terminated or truncated:
            break
    assert terminated and info["fallen"] and reward == 0.0
    assert env._vec.qpos()[0, 0] == info["x"]  # the state rendered is the one that fell
    frame = env.render()
    np.testing.assert_array_equal(env.render(), frame)
    terrain = env._vec.profiles[0].heights.copy()
    env.reset()  # one new terrain per episode, drawn here
    assert not np.array_equal(env._vec.profiles[0].heights, terrain)
    assert env._vec.qpos()[0, 0] == 0.0


def test_the_single_env_reports_its_level_errors_and_frame_rate():
    from plaid.envs.config import EnvConfig
    from plaid.envs.single import BipedEnv

    env = BipedEnv("flat", EnvConfig(control_hz=60))
    assert env.metadata["render_fps"] == 60 and BipedEnv.metadata["render_fps"] == 30
    env.reset(seed=0)
    assert env.level == 1.0 and env.physics_errors == 0
    with pytest.raises(ValueError, match="no options"):
        env.reset(options={"reset_mask": [True]})


def test_rendering_is_attached_by_whoever_makes_the_env():
    from plaid.envs.single import BipedEnv

    env = gym.make("plaid/Biped-flat-v0", render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (270, 480, 3)
    assert BipedEnv("flat").render() is None
    with pytest.raises(ValueError, match="needs a renderer.*make_biped_env"):
        BipedEnv("flat", render_mode="rgb_array")
    with pytest.raises(ValueError, match="not one of"):
        gym.make("plaid/Biped-flat-v0", render_mode="ansi")
    frames = gym.make("plaid/Biped-flat-v0", render_mode="rgb_array_list")  # gym's collection
    frames.reset(seed=0)
    frames.step(np.zeros(11, dtype=np.float32))
    assert len(frames.render()) == 2
