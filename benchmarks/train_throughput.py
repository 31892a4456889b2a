"""End-to-end training throughput against the env's physics floor, measured in the same run.

Runs the default PPO trainer (64 envs, the paper's networks) for ``--updates`` updates without
evaluation and reports its env steps per second (rollouts and updates together), the share of
time in each part, and the bare ``mujoco.batch`` physics floor of the same models measured right
after (``benchmarks/env_throughput.py``'s replay method). ``ratio`` = training / floor.

    python benchmarks/train_throughput.py --json
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import tempfile
import time
from pathlib import Path

import torch

from plaid.config import apply_overrides
from plaid.train.runner import TrainConfig, Trainer

from _report import emit


def _env_benchmark():
    path = Path(__file__).with_name("env_throughput.py")
    spec = importlib.util.spec_from_file_location("env_throughput", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=12)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    base = TrainConfig()
    config = apply_overrides(dataclasses.replace(base, eval_every=0,
                                                 checkpoint_every=10**6), args.overrides)
    per_update = config.num_envs * config.ppo.num_steps
    config = dataclasses.replace(config, total_steps=per_update * args.updates)
    trainer = Trainer(config, tempfile.mkdtemp(prefix="train_throughput_"))
    trainer._evaluate = lambda: {}  # no evaluation

    # time the parts: wrap the env step and the update
    parts = {"env": 0.0, "update": 0.0}
    env_step, update = trainer.env.step, trainer.algo.update

    def timed(name, fn):
        def call(*a, **k):
            t = time.perf_counter()
            out = fn(*a, **k)
            parts[name] += time.perf_counter() - t
            return out
        return call

    trainer.env.step = timed("env", env_step)
    trainer.algo.update = timed("update", update)
    start = time.perf_counter()
    summary = trainer.run(progress=False)
    total = time.perf_counter() - start
    torch.set_num_threads(1)
    floor = _env_benchmark().measure(config.num_envs, config.task, config.env.substeps,
                                     blocks=10, steps=10, threads=config.physics_threads)
    result = {
        "num_envs": config.num_envs,
        "train_steps_per_s": summary["steps_per_s"],
        "physics_floor_steps_per_s": floor["physics_floor_steps_per_s"],
        "env_steps_per_s_same_run": floor["env_steps_per_s"],
        "ratio": summary["steps_per_s"] / floor["physics_floor_steps_per_s"],
        "share_env": parts["env"] / total,
        "share_update": parts["update"] / total,
        "share_other": 1.0 - (parts["env"] + parts["update"]) / total,
        "updates": summary["updates"],
        "samples_per_update": per_update,
        "hidden": list(config.net.hidden),
        "epochs": config.ppo.epochs,
        "minibatch_size": config.ppo.minibatch_size,
    }
    emit(result, args.json)


if __name__ == "__main__":
    main()
