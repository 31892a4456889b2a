"""benchmarks/env_python.py: the env's Python per step, on a real policy and real physics."""

from plaid.train.runner import Trainer, TrainConfig, load_policy


def test_the_env_python_and_the_physics_are_timed_apart(benchmark_script, tmp_path):
    bench = benchmark_script("env_python")
    config = TrainConfig(num_envs=2, total_steps=2 * 128, eval_every=0, eval_episodes=0)
    Trainer(config, tmp_path).run(progress=False)
    act, train = load_policy(tmp_path, "latest")
    out = bench.env_python(act, train.env_config, 3, steps=4, seed=0)
    assert set(out) == {"python_ms", "physics_ms"}
    assert out["python_ms"] > 0 and out["physics_ms"] > 0
