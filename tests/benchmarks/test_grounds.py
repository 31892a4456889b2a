"""benchmarks/grounds.py: both grounds step the same episodes, and boxes are laid as they walk."""

import numpy as np

from plaid.envs.config import EnvConfig


def test_both_grounds_are_timed_over_the_same_steps(benchmark_script):
    bench = benchmark_script("grounds")
    out = bench.measure(EnvConfig(terrain="steps"), None, envs=2, threads=1, blocks=2, steps=3,
                        seed=0)
    assert out["heightfield_steps_per_s"] > 0 and out["boxes_steps_per_s"] > 0
    assert out["speedup"] > 0 and out["layings_per_1000_steps"] >= 0


def test_the_layings_are_counted(benchmark_script):
    bench = benchmark_script("grounds")
    side = bench.Timed(EnvConfig(terrain="gaps", ground="boxes"), envs=2, threads=1, seed=0)
    side.env.physics.qpos[:, 0] = 1.5  # past the first window's 1 m: laid again at the step
    side.run(None, 1, np.random.default_rng(0))
    assert side.steps == 2 and side.laid >= 1 and side.seconds > 0
