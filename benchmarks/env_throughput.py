"""Throughput of the vectorised env against the bare physics of the same models.

The env runs N bipeds (physics, observations, reward, falls, resets with new terrains) under a
fixed random policy; before each step its whole integration state is recorded. The physics
floor then replays those states through a bare ``mujoco.batch.Batch`` of the same models, the
same substeps and threads: the same physics work with nothing else. The two are timed in
alternating blocks of 10 steps, so that the machine's noise falls on both alike; ``ratio`` is
total floor time over total env time, ``ratio_median_block`` the median over blocks.

    python benchmarks/env_throughput.py --json
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import mujoco
import mujoco.batch
import numpy as np

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv

from _report import emit


def measure(num_envs: int, terrain: str, substeps: int, blocks: int, steps: int,
            threads: int, seed: int = 0) -> dict:
    env = BipedVectorEnv(num_envs, EnvConfig(terrain=terrain, substeps=substeps),
                         num_threads=threads, seed=seed)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    floor = mujoco.batch.Batch(env.models[0], num_envs, threads, persistent=True)
    floor.set_models(env.models)
    for _ in range(5):  # warm up both
        env.step(rng.uniform(-0.3, 0.3, (num_envs, 11)))
        floor.step(nstep=substeps)
    env_time = floor_time = 0.0
    resets = 0
    block_ratios = []
    for _ in range(blocks):
        env_block = floor_block = 0.0
        actions = rng.uniform(-0.3, 0.3, (steps, num_envs, 11))
        states = np.empty((steps,) + env.batch.state.shape)
        start = time.perf_counter()
        for k in range(steps):
            states[k] = env.batch.state
            _, _, terminated, truncated, _ = env.step(actions[k])
            resets += int((terminated | truncated).sum())
        env_block = time.perf_counter() - start
        floor.set_models(env.models)
        state = floor.state
        for k in range(steps):
            state[:] = states[k]
            start = time.perf_counter()
            floor.step(nstep=substeps)
            floor_block += time.perf_counter() - start
        env_time += env_block
        floor_time += floor_block
        block_ratios.append(floor_block / env_block)
    total = blocks * steps * num_envs
    return {
        "env_steps_per_s": total / env_time,
        "physics_floor_steps_per_s": total / floor_time,
        "ratio": floor_time / env_time,
        "ratio_median_block": float(np.median(block_ratios)),
        "resets_per_1000_steps": 1000.0 * resets / total,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[64, 16, 256])
    parser.add_argument("--terrain", default="flat")
    parser.add_argument("--extra-terrains", nargs="*", default=["mixed"],
                        help="also measured at the first --num-envs")
    parser.add_argument("--substeps", type=int, default=EnvConfig().substeps)
    parser.add_argument("--threads", type=int, default=0, help="0: all cores")
    parser.add_argument("--blocks", type=int, default=30)
    parser.add_argument("--steps", type=int, default=10, help="env steps per block")
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args()

    main_n = args.num_envs[0]
    result: dict = {"num_envs": main_n, "terrain": args.terrain, "substeps": args.substeps,
                    "timestep": EnvConfig(substeps=args.substeps).timestep,
                    "threads": args.threads or os.cpu_count(), "mujoco": mujoco.__version__,
                    "machine": platform.machine()}
    result.update(measure(main_n, args.terrain, args.substeps, args.blocks, args.steps,
                          args.threads))
    for n in args.num_envs[1:]:
        r = measure(n, args.terrain, args.substeps, args.blocks, args.steps, args.threads)
        result[f"n{n}"] = {k: round(v, 3) for k, v in r.items()}
    for terrain in args.extra_terrains:
        r = measure(main_n, terrain, args.substeps, args.blocks, args.steps, args.threads)
        result[terrain] = {k: round(v, 3) for k, v in r.items()}
    emit(result, args.json)


if __name__ == "__main__":
    main()
