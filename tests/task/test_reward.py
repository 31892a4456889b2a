"""Reward terms against hand-computed values."""

import math

import numpy as np
import pytest

from plaid.task.reward import (JOINT_WEIGHTS, TERMS, RewardConfig, RewardScales, RewardWeights,
                               reward_terms, total_reward)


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
    trained = RewardConfig(train_weights=RewardWeights(pose=0.35, velocity=0.3))
    np.testing.assert_allclose(total_reward(trained, terms), 0.35 * 0.5 + 0.35)
    with pytest.raises(ValueError, match="sum to 1"):
        RewardConfig(train_weights=RewardWeights(velocity=0.3))


def test_speed_gate_pays_for_progress_by_hand():
    # perfect imitation (sum 1) at 0, 0.5, 1 and 2 m/s, and backwards
    terms = {k: np.ones(5) for k in TERMS}
    v = np.array([0.0, 0.5, 1.0, 2.0, -1.0])
    np.testing.assert_allclose(total_reward(RewardConfig(), terms, v), 1.0)  # no gate
    full = RewardConfig(speed_gate=1.0)
    np.testing.assert_allclose(total_reward(full, terms, v), [0.0, 0.5, 1.0, 1.0, 0.0])
    half = RewardConfig(speed_gate=0.5)
    np.testing.assert_allclose(total_reward(half, terms, v), [0.5, 0.75, 1.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="velocity"):
        total_reward(full, terms)
    with pytest.raises(ValueError, match="speed_gate"):
        RewardConfig(speed_gate=1.5)
