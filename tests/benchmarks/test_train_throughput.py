"""benchmarks/train_throughput.py: the trainer it measures, and its floor probe on real physics."""

import numpy as np
import pytest

from plaid.config import ConfigError
from plaid.physics.batch import BatchPhysics
from plaid.physics.biped import build_model
from plaid.physics.terrain import TerrainGrid


@pytest.fixture(scope="module")
def bench(benchmark_script):
    return benchmark_script("train_throughput")


def test_the_trainer_measured_is_the_main_jobs_stage_or_the_defaults(bench):
    name, config = bench.base_config("plaid", None)
    assert name == "rl_flat" and config.task == "flat" and config.net.kind == "blind"
    assert config.ppo.update_dtype == "float32" and not config.init  # the preset's, no start
    name, config = bench.base_config("plaid", "tl_steps")
    assert config.task == "steps" and config.net.kind == "sighted" and not config.init
    assert bench.base_config("none", None)[0] == "defaults"
    with pytest.raises(ConfigError, match="distill_steps.*not an RL stage"):
        bench.base_config("plaid", "distill_steps")
    with pytest.raises(ConfigError, match="--stage needs a --preset"):
        bench.base_config("none", "rl_flat")


def test_the_probe_steps_a_copy_and_leaves_the_training_its_own(bench):
    physics = BatchPhysics(build_model(TerrainGrid(length=10.0, flat_start=1.0), substeps=2), 2,
                           num_threads=1)
    physics.reset(np.arange(2))
    physics.qvel[:, 0] = [0.2, 0.6]
    physics.start_warning_counts()
    twin = BatchPhysics(build_model(TerrainGrid(length=10.0, flat_start=1.0), substeps=2), 2,
                        num_threads=1)
    twin.reset(np.arange(2))
    twin.state[:] = physics.state
    twin.forward()
    twin.start_warning_counts()
    probe = bench.FloorProbe(physics, every=2)
    for _ in range(4):
        physics.step(2)
        twin.step(2)
    assert probe.calls == 4 and probe.probes == 2
    np.testing.assert_array_equal(physics.state, twin.state)  # the training's own steps
    # the last probe stepped the state before the 4th step, with its controls: the same step
    np.testing.assert_array_equal(probe.bare.state, physics.state)
    assert probe.seconds > 0 and probe.overhead >= probe.seconds
    assert probe.steps_per_s == pytest.approx(2 * 2 / probe.seconds)
    with pytest.raises(ValueError, match="probe-every"):
        bench.FloorProbe(physics, every=0)


def test_an_updates_flops_are_its_products_forward_and_backward(bench, tmp_path):
    from plaid.algos.ppo import PPOConfig
    from plaid.networks import NetConfig
    from plaid.train.runner import TrainConfig, Trainer
    config = TrainConfig(task="flat", num_envs=4, total_steps=64, eval_every=0, eval_episodes=0,
                         ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64),
                         net=NetConfig(hidden=(32, 32)), torch_threads=1, physics_threads=1)
    trainer = Trainer(config, tmp_path)
    trainer.run(progress=False)
    # blind nets read 54 features: policy 54-32-32-11, value 54-32-32-1; 2 FLOPs per multiply-add
    policy, value = 2 * (54 * 32 + 32 * 32 + 32 * 11), 2 * (54 * 32 + 32 * 32 + 32 * 1)
    expected = (17 * 4 * value         # the values of the 16 + 1 steps' observations
                + 64 * policy          # the old log-probabilities
                + 2 * 64 * (policy + value)  # one minibatch of 64: forward, weight gradients
                + 64 * 2 * (32 * 32 + 32 * 11 + 32 * 32 + 32 * 1))  # input gradients past layer 1
    assert bench.update_flops(trainer.algo) == expected


def test_the_gemm_rate_is_the_products_flops_over_its_best_time(bench, monkeypatch):
    ticks = iter(range(1000))
    monkeypatch.setattr(bench.time, "perf_counter", lambda: float(next(ticks)) ** 1.5)
    # the clock's k-th reading is k ** 1.5: the first timing (0 -> 1 s) is the shortest
    assert bench.gemm_rate(8, 4, 2, repeats=5) == pytest.approx(2 * 8 * 4 * 2 / 1.0)
