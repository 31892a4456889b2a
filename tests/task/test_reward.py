"""Reward terms against hand-computed values."""

import math

import numpy as np
import pytest

from plaid.task.reward import (JOINT_WEIGHTS, TERMS, RewardConfig, RewardScales, RewardWeights,
                               hanging_soles, reward_terms, total_reward)
from plaid.task.shaping import TrainingShaping


def call(config=RewardConfig(), **changes):
    n = 1
    args = dict(
        joint_angles=np.zeros((n, 11)), ref_angles=np.zeros((n, 11)),
        joint_velocities=np.zeros((n, 11)), ref_velocities=np.zeros((n, 11)),
        com_velocity=np.ones(n), end_effectors=np.zeros((n, 4, 2)),
        ref_end_effectors=np.zeros((n, 4, 2)), root_height=np.ones(n),
        ref_root_height=np.ones(n), torque_fraction=np.zeros((n, 11)),
    )
    args.update(changes)
    return reward_terms(config, **args)


def test_perfect_imitation_scores_one():
    terms = call()
    assert set(terms) == set(TERMS) == set(RewardWeights.__dataclass_fields__)
    for value in terms.values():
        np.testing.assert_allclose(value, 1.0)
    np.testing.assert_allclose(total_reward(RewardConfig(), terms), 1.0)


def test_each_term_by_hand():
    angles = np.zeros((1, 11))
    angles[0, 7] = 0.5  # right ankle, weight 0.2
    angles[0, 5] = 0.2  # right hip, weight 0.3
    assert JOINT_WEIGHTS[7] == 0.2 and JOINT_WEIGHTS[5] == 0.3
    t = call(joint_angles=angles)
    np.testing.assert_allclose(t["pose"], math.exp(-2.0 * (0.2 * 0.25 + 0.3 * 0.04)))
    vel = np.zeros((1, 11))
    vel[0, 0] = 3.0  # neck
    np.testing.assert_allclose(call(joint_velocities=vel)["joint_velocity"],
                               math.exp(-0.01 * 0.3 * 9.0))
    np.testing.assert_allclose(call(com_velocity=np.array([0.5]))["velocity"],
                               math.exp(-2.0 * 0.25))
    ee = np.zeros((1, 4, 2))
    ee[0, 1] = [0.1, -0.1]
    np.testing.assert_allclose(call(end_effectors=ee)["end_effector"], math.exp(-20.0 * 0.02))
    np.testing.assert_allclose(call(root_height=np.array([0.9]))["root_height"],
                               math.exp(-40.0 * 0.01))
    tau = np.zeros((1, 11))
    tau[0, :] = 0.5
    np.testing.assert_allclose(call(torque_fraction=tau)["torque"], math.exp(-2.0 * 0.25))


def test_a_rows_terms_do_not_depend_on_the_batch_it_is_in():
    # the inputs laid out as the env makes them: the bodies' (x, z) a strided view of MuJoCo's
    # (x, y, z), the end effectors picked from it, the clip's bodies (x, z, vx, vz)
    rng = np.random.default_rng(3)
    n, ee = 64, [3, 5, 8, 11]
    xpos, clip = rng.normal(size=(n, 12, 3)), rng.normal(size=(n, 12, 4))
    rest = dict(joint_angles=rng.normal(size=(n, 11)), ref_angles=rng.normal(size=(n, 11)),
                joint_velocities=rng.normal(size=(n, 11)),
                ref_velocities=rng.normal(size=(n, 11)), com_velocity=rng.normal(size=n),
                root_height=rng.normal(size=n), ref_root_height=rng.normal(size=n),
                torque_fraction=rng.random((n, 11)))

    def terms(rows):
        bodies = xpos[rows][..., ::2]
        return reward_terms(RewardConfig(), end_effectors=bodies[:, ee] - bodies[:, :1],
                            ref_end_effectors=clip[rows][:, ee, :2],
                            **{k: v[rows] for k, v in rest.items()})

    full = terms(slice(None))
    for i in range(n):  # each row alone: the same bits (the end effectors differed in 11 of 64)
        alone = terms(slice(i, i + 1))
        for term in TERMS:
            assert alone[term][0] == full[term][i], (term, i)


def test_weights_must_sum_to_one_and_be_non_negative():
    with pytest.raises(ValueError, match="sum to 1"):
        RewardWeights(pose=0.9)
    with pytest.raises(ValueError, match="'torque'"):
        RewardWeights(torque=-0.05, pose=0.55)
    with pytest.raises(ValueError, match="'pose'"):
        RewardScales(pose=-1.0)
    w = RewardWeights(pose=0.5, joint_velocity=0.0)
    assert abs(sum(w.__dict__.values()) - 1.0) < 1e-9


def test_training_weights_replace_the_weights_by_hand():
    # pose 0.5 and velocity 0.0 of the terms: the paper's weights pay 0.45 * 0.5 + 0.55,
    # training weights of pose 0.35 and velocity 0.3 pay 0.35 * 0.5 + 0.35
    terms = {k: np.ones(2) for k in TERMS}
    terms["pose"], terms["velocity"] = np.full(2, 0.5), np.zeros(2)
    np.testing.assert_allclose(total_reward(RewardConfig(), terms), 0.45 * 0.5 + 0.35)
    trained = RewardWeights(pose=0.35, velocity=0.3)
    np.testing.assert_allclose(total_reward(RewardConfig(), terms, weights=trained),
                               0.35 * 0.5 + 0.35)
    with pytest.raises(ValueError, match="sum to 1"):
        TrainingShaping(reward_weights=RewardWeights(velocity=0.3))


def test_speed_gate_pays_for_progress_by_hand():
    # perfect imitation (sum 1) at 0, 0.5, 1 and 2 m/s, and backwards
    terms = {k: np.ones(5) for k in TERMS}
    v = np.array([0.0, 0.5, 1.0, 2.0, -1.0])
    reward = RewardConfig()
    np.testing.assert_allclose(total_reward(reward, terms, v), 1.0)  # no gate
    np.testing.assert_allclose(total_reward(reward, terms, v, speed_gate=1.0),
                               [0.0, 0.5, 1.0, 1.0, 0.0])
    np.testing.assert_allclose(total_reward(reward, terms, v, speed_gate=0.5),
                               [0.5, 0.75, 1.0, 1.0, 0.5])
    # the gate's progress is against the target speed: 1 at 2 m/s of a 2 m/s target
    np.testing.assert_allclose(total_reward(RewardConfig(target_speed=2.0), terms, v,
                                            speed_gate=1.0), [0.0, 0.25, 0.5, 1.0, 0.0])
    with pytest.raises(ValueError, match="velocity"):
        total_reward(reward, terms, speed_gate=1.0)


def test_hanging_soles_by_hand():
    # level ground with a 30 cm gap, 90 cm deep, from x = 1.0 to 1.3 (samples 10 cm apart);
    # the surface a foot stands on fills it to its rim
    x = np.arange(0.0, 2.01, 0.1)
    heights = np.where((x > 1.05) & (x < 1.25), -0.9, 0.0)[None].repeat(2, axis=0)
    surface = np.zeros_like(heights)
    r = 0.03
    soles = np.array([
        # over the gap with its bottom at the rim; 10 cm above it; on the ground; sunk in it
        [[1.15, r], [1.15, r + 0.1], [0.5, r], [1.15, -0.3]],
        # at the ground's level beside the gap (x = 0.9 and 1.4); 1 cm above the rim over it
        [[0.9, r], [1.4, r], [1.15, r + 0.01], [1.15, r + 0.03]],
    ])
    np.testing.assert_array_equal(
        hanging_soles(soles, r, heights, surface, x_min=0.0, dx=0.1), [2, 1])


def test_foothold_takes_a_share_of_the_reward_per_hanging_sole_by_hand():
    terms = {k: np.full(4, 0.8) for k in TERMS}  # a reward of 0.8 before the foothold
    hanging = np.array([0, 1, 2, 5])
    np.testing.assert_allclose(total_reward(RewardConfig(), terms, hanging=hanging), 0.8)
    np.testing.assert_allclose(total_reward(RewardConfig(), terms, hanging=hanging,
                                            foothold=0.25), [0.8, 0.6, 0.4, 0.0])
    with pytest.raises(ValueError, match="hanging"):
        total_reward(RewardConfig(), terms, foothold=0.25)
