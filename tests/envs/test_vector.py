"""The vector env against hand-computed values and MuJoCo's own functions."""

import dataclasses

import mujoco
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.physics.biped import BODIES, NUM_JOINTS
from plaid.task import observations as O
from plaid.task.reward import RewardConfig, RewardWeights
from plaid.task.shaping import TrainingShaping


def tracking_actions(env: BipedVectorEnv) -> np.ndarray:
    """Absolute-mode actions whose PD targets are the clip's pose at each env's phase."""
    ref, _, _ = env._gait_table.lookup(env.phase())
    return np.clip((ref - env._ctrl_mid) / env._ctrl_half, -1, 1)


def test_spaces_and_metadata():
    env = BipedVectorEnv(3, seed=0)
    assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert env.single_observation_space.shape == (104,)
    assert env.observation_space.shape == (3, 104)
    assert env.action_space.shape == (3, NUM_JOINTS)
    obs, info = env.reset(seed=1)
    assert obs.shape == (3, 104) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)


def test_reset_starts_in_the_clip_state():
    env = BipedVectorEnv(4, seed=3)
    obs, _ = env.reset(seed=3)
    phase = env.phase()
    assert len(set(np.round(phase, 6))) == 4  # random start phases
    _, _, height = env._gait_table.lookup(phase)
    np.testing.assert_allclose(obs[:, O.ROOT_HEIGHT][:, 0], height, atol=1e-5)
    np.testing.assert_allclose(obs[:, O.PHASE][:, 0], np.mod(phase, 1), atol=1e-6)
    bins = np.minimum((np.mod(phase, 1) * 4).astype(int), 3)
    np.testing.assert_array_equal(obs[:, O.PHASE_ONE_HOT].argmax(1), bins)
    assert obs[:, O.PHASE_ONE_HOT].sum(1).tolist() == [1, 1, 1, 1]
    np.testing.assert_array_equal(obs[:, O.TERRAIN], 0.0)  # flat ground
    # the torso's relative position is zero; the head is above the root
    np.testing.assert_allclose(obs[:, 1:3], 0.0, atol=1e-6)
    head = O.BODY_POSITIONS.start + 2 * BODIES.index("head")
    assert (obs[:, head + 1] > 0.5).all()
    # the root moves forward at the clip's speed
    vx = obs[:, O.BODY_VELOCITIES.start]
    np.testing.assert_allclose(vx, env.gait.config.speed, atol=1e-6)


def test_observed_velocities_match_mujoco():
    env = BipedVectorEnv(2, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        obs, *_ = env.step(rng.uniform(-0.2, 0.2, (2, NUM_JOINTS)))
    model = env.batch.get_model(1)
    data = env.batch.get_data(1)
    mujoco.mj_forward(model, data)
    res = np.zeros(6)
    for b, name in enumerate(BODIES):
        # XBODY: the velocity of the body's frame origin, world orientation
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, model.body(name).id,
                                 res, 0)
        got = obs[1, O.BODY_VELOCITIES.start + 2 * b: O.BODY_VELOCITIES.start + 2 * b + 2]
        np.testing.assert_allclose(got, res[[3, 5]], atol=1e-4, err_msg=name)
        rel = data.xpos[model.body(name).id] - data.xpos[model.body("torso").id]
        got = obs[1, O.BODY_POSITIONS.start + 2 * b: O.BODY_POSITIONS.start + 2 * b + 2]
        np.testing.assert_allclose(got, rel[[0, 2]], atol=1e-5, err_msg=name)


def test_reward_is_the_weighted_sum_of_its_terms():
    env = BipedVectorEnv(4, seed=0)
    env.reset(seed=0)
    weights = dataclasses.asdict(RewardWeights())
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(tracking_actions(env))
        assert set(weights) <= set(info)
        expected = sum(w * info[k] for k, w in weights.items())
        np.testing.assert_allclose(np.where(terminated, 0.0, expected), reward, rtol=1e-12)
        assert ((reward >= 0) & (reward <= 1)).all()
        for k in weights:
            assert ((info[k] >= 0) & (info[k] <= 1)).all()
    # tracking the clip from the clip's state scores well
    assert reward.mean() > 0.6


def test_velocity_term_uses_the_centre_of_mass_velocity():
    env = BipedVectorEnv(1, seed=0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(tracking_actions(env))
    model, data = env.batch.get_model(0), env.batch.get_data(0)
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    v = data.subtree_linvel[model.body("torso").id][0]
    np.testing.assert_allclose(info["velocity"][0], np.exp(-2.0 * (v - 1.0) ** 2), rtol=1e-6)


def test_same_seed_same_trajectories_and_other_seeds_differ():
    def run(seed):
        env = BipedVectorEnv(3, EnvConfig(terrain="steps", episode_seconds=0.5), seed=seed)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(7)
        out = [obs]
        for _ in range(40):  # crosses several auto-resets
            obs, reward, *_ = env.step(rng.uniform(-1, 1, (3, NUM_JOINTS)))
            out += [obs, reward[:, None]]
        return np.concatenate([o.reshape(3, -1) for o in out], axis=1), env.profiles

    a, pa = run(11)
    b, pb = run(11)
    c, _ = run(12)
    np.testing.assert_array_equal(a, b)
    for x, y in zip(pa, pb):
        np.testing.assert_array_equal(x.heights, y.heights)
    assert not np.array_equal(a, c)


def test_fall_terminates_with_zero_reward_and_resets():
    env = BipedVectorEnv(2, seed=0)
    env.reset(seed=0)
    qpos = env.physics.qpos
    qpos[0, 1] = -0.6  # drop the root of env 0 near the ground...
    qpos[0, 2] = 1.5  # ...lying on its back
    env.batch.forward([0])
    for _ in range(30):
        obs, reward, terminated, truncated, info = env.step(tracking_actions(env))
        if terminated[0]:
            break
    assert terminated[0] and not truncated[0]
    assert reward[0] == 0.0 and info["fallen"][0] and not info["physics_error"][0]
    assert info["_final_obs"][0] and not info["_final_obs"][1]
    assert info["final_obs"][0, 0] < 0.4  # the torso was low when it fell
    assert obs[0, 0] > 0.8  # the next episode starts standing
    assert info["_ended_episode"].tolist() == [True, False] and info["ended_episode"]["l"][0] >= 1
    assert env._steps[0] == 0


def test_time_limit_truncates():
    env = BipedVectorEnv(2, EnvConfig(episode_seconds=0.5), seed=0)  # 15 control steps
    env.reset(seed=0)
    for t in range(15):
        _, _, terminated, truncated, info = env.step(tracking_actions(env))
        assert not terminated.any()
        assert truncated.all() == (t == 14)
    assert (info["ended_episode"]["l"] == 15).all() and info["_ended_episode"].all()


def test_physics_failure_is_contained():
    def run(inject):
        env = BipedVectorEnv(3, seed=5)
        env.reset(seed=5)
        if inject:
            env.physics.qvel[1, 4] = np.nan
        infos, obs_all = [], []
        for _ in range(4):
            obs, reward, terminated, truncated, info = env.step(tracking_actions(env))
            infos.append((reward.copy(), terminated.copy(), info["physics_error"].copy()))
            obs_all.append(obs)
        return env, infos, np.stack(obs_all)

    env, infos, obs = run(True)
    _, twin_infos, twin_obs = run(False)
    reward, terminated, error = infos[0]
    assert error.tolist() == [False, True, False]
    assert terminated[1] and reward[1] == 0.0
    assert env.physics_errors == 1
    assert np.isfinite(obs).all()
    # the other envs are exactly as they would have been
    np.testing.assert_array_equal(obs[:, [0, 2]], twin_obs[:, [0, 2]])
    assert not any(e.any() for _, _, e in infos[1:])


def test_large_velocity_counts_as_physics_failure():
    env = BipedVectorEnv(2, seed=0)
    env.reset(seed=0)
    env.physics.qvel[0, 6] = 1e6
    _, _, terminated, _, info = env.step(tracking_actions(env))
    assert info["physics_error"][0] and terminated[0] and not info["physics_error"][1]


def test_action_mapping_absolute_and_residual():
    env = BipedVectorEnv(1, seed=0)
    env.reset(seed=0)
    np.testing.assert_allclose(env._targets(-np.ones((1, 11))), env.index.joint_range[None, :, 0])
    np.testing.assert_allclose(env._targets(np.ones((1, 11))), env.index.joint_range[None, :, 1])
    res = BipedVectorEnv(1, EnvConfig(action_mode="residual", residual_scale=0.5), seed=0)
    res.reset(seed=0)
    ref = res.gait.joint_angles(res.phase())
    lo, hi = res.index.joint_range[:, 0], res.index.joint_range[:, 1]
    np.testing.assert_allclose(res._targets(np.zeros((1, 11))), np.clip(ref, lo, hi), atol=1e-5)
    np.testing.assert_allclose(res._targets(0.2 * np.ones((1, 11))),
                               np.clip(ref + 0.1, lo, hi), atol=1e-5)


def test_actions_are_clipped_to_the_unit_box():
    env = BipedVectorEnv(1, seed=0)
    env.reset(seed=0)
    env.step(5 * np.ones((1, 11)))
    np.testing.assert_allclose(env.physics.ctrl[0], env.index.joint_range[:, 1])


def test_evaluation_scores_the_reward_without_its_speed_gate_or_training_weights():
    shaping = TrainingShaping(speed_gate=0.5,
                              reward_weights=RewardWeights(pose=0.35, velocity=0.3))
    cfg = EnvConfig(action_mode="residual", reward=RewardConfig(target_speed=1.2),
                    training=shaping, episode_seconds=1.0)
    measured = cfg.for_evaluation()
    assert measured.training == TrainingShaping()
    # the same steps pay the ungated reward in the measured env; the gated one pays less
    rewards = {}
    for name, config in (("gated", cfg), ("measured", measured),
                         ("plain", EnvConfig(action_mode="residual",
                                             reward=RewardConfig(target_speed=1.2),
                                             episode_seconds=1.0))):
        env = BipedVectorEnv(2, config, num_threads=1, seed=3)
        env.reset(seed=3)
        rewards[name] = np.array([env.step(np.zeros((2, 11)))[1] for _ in range(5)])
    np.testing.assert_array_equal(rewards["measured"], rewards["plain"])
    assert (rewards["gated"] < rewards["plain"]).all()


def test_bad_actions_are_a_clear_error():
    env = BipedVectorEnv(2, seed=0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(2, 11\)"):
        env.step(np.zeros((2, 10)))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full((2, 11), np.nan))
    with pytest.raises(ValueError, match="num_envs"):
        BipedVectorEnv(0)
    with pytest.raises(ValueError, match="terrains_per_env"):
        BipedVectorEnv(2, terrains_per_env=["flat"])


def test_first_observation_matches_mujoco_kinematics():
    """After a reset the observation comes from the clip's table, not from a Batch.forward:
    it must agree with MuJoCo's kinematics of the reset state."""
    env = BipedVectorEnv(3, seed=2)
    obs, _ = env.reset(seed=2)
    for i in range(3):
        model, data = env.batch.get_model(i), env.batch.get_data(i)
        mujoco.mj_forward(model, data)
        res = np.zeros(6)
        torso = data.xpos[model.body("torso").id]
        for b, name in enumerate(BODIES):
            body = model.body(name).id
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, body, res, 0)
            k = O.BODY_VELOCITIES.start + 2 * b
            np.testing.assert_allclose(obs[i, k:k + 2], res[[3, 5]], atol=1e-3, err_msg=name)
            k = O.BODY_POSITIONS.start + 2 * b
            np.testing.assert_allclose(obs[i, k:k + 2], (data.xpos[body] - torso)[[0, 2]],
                                       atol=2e-5, err_msg=name)
        np.testing.assert_allclose(obs[i, 0], torso[2], atol=1e-6)  # flat ground at height 0


@pytest.mark.parametrize("ground", ["heightfield", "boxes"])
def test_a_state_saved_at_a_reset_continues_exactly(ground):
    # 0.1 s episodes end every 3 steps; the state right after a same-step reset holds the
    # clip-table observation of the new episode, which a restored env must return as it is
    config = EnvConfig(terrain="steps", action_mode="residual", episode_seconds=0.1,
                       ground=ground)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (8, 2, NUM_JOINTS))
    env = BipedVectorEnv(2, config, num_threads=1, seed=3)
    env.reset(seed=3)
    for a in actions[:3]:
        obs, *_ = env.step(a)
    state = env.get_state()
    other = BipedVectorEnv(2, config, num_threads=1, seed=99)
    other.reset(seed=99)
    np.testing.assert_array_equal(other.set_state(state), obs)
    for a in actions[3:]:
        want, got = env.step(a), other.step(a)
        for w, g in zip(want[:4], got[:4]):
            np.testing.assert_array_equal(g, w)


def test_without_autoreset_an_ended_env_stays_as_it_ended_and_the_rest_go_on():
    def run(autoreset):
        env = BipedVectorEnv(2, seed=0, autoreset=autoreset)
        env.reset(seed=0)
        qpos = env.physics.qpos
        qpos[0, 1], qpos[0, 2] = -0.6, 1.5  # env 0 lies on its back: it falls at once
        env.batch.forward([0])
        return env, [env.step(tracking_actions(env)) for _ in range(12)]

    env, steps = run(autoreset=False)
    _, reset_steps = run(autoreset=True)
    end = next(t for t, s in enumerate(steps) if s[2][0])
    assert end < 11 and steps[end][4]["_ended_episode"].tolist() == [True, False]
    state = env.physics.state[0].copy()
    for t in range(end + 1, 12):
        obs, reward, terminated, truncated, _ = steps[t]
        assert reward[0] == 0.0 and not terminated[0] and not truncated[0]
        np.testing.assert_array_equal(obs[0], steps[end][0][0])  # its last observation
    np.testing.assert_array_equal(env.physics.state[0], state)
    assert env._steps[0] == end + 1
    for (obs, reward, *_), (obs_r, reward_r, *_) in zip(steps, reset_steps):
        np.testing.assert_array_equal(obs[1], obs_r[1])  # env 1 as with autoreset
        assert reward[1] == reward_r[1]
    env.reset(seed=0)
    assert not env._ended.any() and env.step(tracking_actions(env))[1][0] > 0.0


def test_foothold_charges_a_toe_over_a_gap_in_training_and_never_in_evaluation():
    cfg = EnvConfig(terrain="gaps", ground="heightfield", episode_seconds=1.0,
                    training=TrainingShaping(foothold=0.25))
    assert cfg.for_evaluation().training == TrainingShaping()
    rewards, hanging = {}, None
    for name, config in (("shaped", cfg), ("plain", cfg.for_evaluation())):
        env = BipedVectorEnv(2, config, num_threads=1, seed=5)
        env.reset(seed=5)
        # env 0's biped stands with its right toe over the middle of the first gap
        heights, x = env.profiles[0].heights, env.config.grid.x
        gap = x[np.flatnonzero(heights < -0.5)[0]] + 0.1
        toe = env.physics.sole_points()[0, 1, 0] - env.physics.root_x()[0]
        env.physics.qpos[0, 0] += gap - toe - env.physics.root_x()[0]
        env.physics.forward()
        _, r, term, _, info = env.step(np.zeros((2, NUM_JOINTS)))
        assert not term.any()
        rewards[name] = r
        if name == "shaped":
            hanging = info["hanging_soles"]
        else:
            assert "hanging_soles" not in info
    assert hanging[0] >= 1 and hanging[1] == 0  # env 1 stands on the flat start
    np.testing.assert_allclose(rewards["shaped"],
                               rewards["plain"] * np.clip(1 - 0.25 * hanging, 0, 1))
    assert rewards["shaped"][0] < rewards["plain"][0]
