"""The learners' settings (plaid.algos.config): the shared linear anneal by hand, and each config
one class, re-exported by its learner's module."""

import pytest

from plaid.algos import config


def test_linear_anneal_by_hand():
    # from 1 to 0.2 over 8 steps: 0.1 down per step
    assert [config.linear_anneal(1.0, 0.2, s, 8) for s in (0, 2, 4, 8, 20)] == pytest.approx(
        [1.0, 0.8, 0.6, 0.2, 0.2])
    assert config.linear_anneal(1.0, 0.2, -5, 8) == 1.0  # before the start: the start
    assert config.linear_anneal(0.0, 3.0, 1, 4) == pytest.approx(0.75)  # upwards too
    assert config.linear_anneal(1.0, 0.2, 0, 0) == 0.2  # no steps: the end at once
    assert isinstance(config.linear_anneal(1, 0, 0, 0), float)


def test_the_schedules_are_the_linear_anneal():
    ptd = config.PTDConfig(epsilon_start=0.3, epsilon_end=0.1, epsilon_anneal_steps=10)
    assert ptd.epsilon(5) == config.linear_anneal(0.3, 0.1, 5, 10) == pytest.approx(0.2)
    dist = config.DistillConfig(anneal_updates=4, noise_start=0.2, noise_end=0.0)
    assert dist.beta(1) == pytest.approx(0.75) and dist.noise(1) == pytest.approx(0.15)


def test_the_learner_modules_reexport_their_configs():
    from plaid.algos import distill, ppo, ptd

    assert ppo.PPOConfig is config.PPOConfig and ppo.LR_SCHEDULES is config.LR_SCHEDULES
    assert ptd.PTDConfig is config.PTDConfig and ptd.OPTIMIZERS is config.OPTIMIZERS
    assert distill.DistillConfig is config.DistillConfig and distill.LOSSES is config.LOSSES
