"""End-to-end training throughput against the env's physics floor, measured in the same run.

Runs a PPO stage's trainer for ``--updates`` updates without evaluation and reports its env
steps per second (rollouts and updates together), the share of time in each part, and the
physics floor: the training's own states (every ``--probe-every``-th step's), stepped by a bare
``mujoco.batch`` of the same models with the same controls while the training runs (its time
left out of the training's). ``ratio`` = training / floor.

It also bounds the ratio by the update's products: the FLOPs of one update (one more, untimed,
on the last rollout, counted by PyTorch's ``FlopCounterMode``: its matrix products, forward and
backward), the rate they ran at, and the rate of the hidden layers' product alone (a
minibatch of ``hidden[0]`` features through ``hidden[0] x hidden[1]`` weights, in the update's
dtype, on the trainer's threads, best of 30). ``ratio_free_update`` is the ratio with the
update taking no time; ``ratio_update_at_gemm`` with the update's FLOPs all run at that
product's rate (no optimiser, no elementwise work).

The trainer is the main job's by default: ``--preset plaid``'s ``--stage`` (its first, flat from
scratch with a blind net; a transfer stage such as ``tl_steps`` gets a sighted net, fresh
weights of the same shapes); ``--preset none`` is ``TrainConfig()``'s defaults.

    python benchmarks/train_throughput.py --json
    python benchmarks/train_throughput.py --stage tl_steps --json
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
import time

import mujoco
import mujoco.batch
import torch
from torch.utils.flop_counter import FlopCounterMode

from plaid.config import ConfigError, apply_overrides
from plaid.experiment.config import load_experiment
from plaid.experiment.plan import plan, stage_config
from plaid.train.runner import TrainConfig, Trainer

from _report import emit, timed


class FloorProbe:
    """The physics floor of the training's own states, measured while it trains: every
    ``every``-th physics step of the env, a bare ``mujoco.batch.Batch`` of the same models
    steps the same state with the same controls first (the same substeps and stage), timed.
    Measured in the same seconds as the training, so a noisy machine slows both alike."""

    def __init__(self, physics, every: int):
        if every < 1:
            raise ValueError(f"--probe-every must be >= 1, got {every}")
        self.physics, self.every = physics, every
        batch = physics.batch
        self.bare = mujoco.batch.Batch(physics.models[0], physics.num_envs, batch.nthread,
                                       persistent=True)
        self._ctrl = self.bare.bind("ctrl")
        self.calls = self.probes = 0
        self.seconds = 0.0  # the bare steps
        self.overhead = 0.0  # everything the probe added to the training's wall clock
        step = physics.step

        def probed(substeps, ids=None):
            self.calls += 1
            if self.calls % self.every == 0:
                t0 = time.perf_counter()
                self.bare.set_models(physics.models)
                self.bare.state[:] = batch.state
                self._ctrl[:] = physics.ctrl
                t1 = time.perf_counter()
                self.bare.step(ids, nstep=substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
                t2 = time.perf_counter()
                self.seconds += t2 - t1
                self.overhead += t2 - t0
                self.probes += 1
            return step(substeps, ids)

        physics.step = probed

    @property
    def steps_per_s(self) -> float:
        """Env steps per second of the bare physics (NaN before the first probe)."""
        return self.probes * self.physics.num_envs / self.seconds if self.seconds else math.nan


def update_flops(algo) -> int:
    """The FLOPs of one update of ``algo`` (its matrix products, forward and backward) on the
    observations of the rollout its buffer holds: one more update, run under PyTorch's
    ``FlopCounterMode``. (An update forgets its rollout's ended episodes, so this one values
    no last observations: a few rows of the thousands.)"""
    counter = FlopCounterMode(display=False)
    with counter:
        algo.update()
    return int(counter.get_total_flops())


def gemm_rate(m: int, k: int, n: int, dtype: torch.dtype = torch.float32,
              repeats: int = 30) -> float:
    """FLOP/s of PyTorch's product ``(m, k) @ (k, n)`` in ``dtype`` on its current threads, the
    best of ``repeats`` after a warm-up."""
    a, b = torch.randn(m, k, dtype=dtype), torch.randn(k, n, dtype=dtype)
    a @ b
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - start)
    return 2.0 * m * k * n / best


def base_config(preset: str, stage: str | None) -> tuple[str, TrainConfig]:
    """The name and training config of ``stage`` of ``preset``'s plaid chain (no start, no
    experts)."""
    if preset == "none":
        if stage:
            raise ConfigError("--stage needs a --preset")
        return "defaults", TrainConfig()
    experiment = load_experiment(preset)
    stages = {s.name: s for s in plan("plaid", experiment)}
    name = stage or next(iter(stages))
    if name not in stages or stages[name].role == "distill":
        rl = [n for n, s in stages.items() if s.role != "distill"]
        raise ConfigError(f"--stage {name!r}: not an RL stage of {preset} ({', '.join(rl)})")
    return name, stage_config(stages[name], 0, experiment)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=12)
    parser.add_argument("--preset", default="plaid", help="a preset or YAML file, or none")
    parser.add_argument("--stage", default=None, help="an RL stage of the preset's chain")
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--probe-every", type=int, default=8,
                        help="the floor steps every this many env steps' states bare")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    stage, base = base_config(args.preset, args.stage)
    config = apply_overrides(dataclasses.replace(base, eval_every=0, eval_episodes=0,
                                                 stop_success=0.0, checkpoint_every=10**6),
                             args.overrides)
    per_update = config.num_envs * config.ppo.num_steps
    config = dataclasses.replace(config, total_steps=per_update * args.updates)
    trainer = Trainer(config, tempfile.mkdtemp(prefix="train_throughput_"))
    trainer._evaluate = lambda: {}  # no evaluation

    # time the parts: wrap the env step and the update; the probe's time is the floor's
    parts = {"env": 0.0, "update": 0.0}
    probe = FloorProbe(trainer.env.physics, args.probe_every)
    env_step, update = trainer.env.step, trainer.algo.update

    trainer.env.step = timed(parts, "env", env_step)
    trainer.algo.update = timed(parts, "update", update)
    start = time.perf_counter()
    summary = trainer.run(progress=False)
    total = time.perf_counter() - start - probe.overhead
    env_time = parts["env"] - probe.overhead
    train_rate = summary["steps"] / total
    trainer.algo.update = update  # the counted update is not one of the timed ones
    flops = update_flops(trainer.algo)
    dtype = torch.bfloat16 if trainer.config.ppo.update_dtype == "bfloat16" else torch.float32
    hidden = config.net.hidden
    torch.set_num_threads(config.torch_threads)  # the update's threads
    gemm = gemm_rate(min(config.ppo.minibatch_size, per_update), hidden[0],
                     hidden[1] if len(hidden) > 1 else hidden[0], dtype)
    without_update = total - parts["update"]
    update_at_gemm = flops * summary["updates"] / gemm  # seconds
    result = {
        "preset": args.preset, "stage": stage, "algo": config.algo,
        "net": config.net.kind, "update_dtype": trainer.config.ppo.update_dtype,
        "num_envs": config.num_envs,
        "train_steps_per_s": round(train_rate, 1),
        "physics_floor_steps_per_s": round(probe.steps_per_s, 1),
        "ratio": train_rate / probe.steps_per_s,
        "floor_probes": probe.probes,
        "share_env": env_time / total,
        "share_update": parts["update"] / total,
        "share_other": 1.0 - (env_time + parts["update"]) / total,
        "update_gflop": round(flops / 1e9, 3),
        "update_gflop_per_s": round(flops * summary["updates"] / parts["update"] / 1e9, 1),
        "gemm_gflop_per_s": round(gemm / 1e9, 1),
        "ratio_free_update": summary["steps"] / without_update / probe.steps_per_s,
        "ratio_update_at_gemm": summary["steps"] / (without_update + update_at_gemm)
        / probe.steps_per_s,
        "updates": summary["updates"],
        "samples_per_update": per_update,
        "hidden": list(config.net.hidden),
        "epochs": config.ppo.epochs,
        "minibatch_size": config.ppo.minibatch_size,
    }
    emit(result, args.json)


if __name__ == "__main__":
    main()
