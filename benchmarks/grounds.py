"""The env on a ground of boxes against the height field: steps per second on every task.

For each task, two envs of ``--envs`` bipeds with the same seed, one for each ``env.ground``
(``heightfield``, ``boxes``: plaid.physics.ground), act with the policy of ``--run`` (its mean
actions; without ``--run``, small random actions) and step in alternating blocks of
``--steps`` steps, so that the machine's noise falls on both alike. Everything an env step
does is timed (physics, observations, reward, resets, and the boxes laid again as the bipeds
walk), the policy's call not. Reports each ground's env steps per second, the speed-up of
boxes, and how often the boxes were laid again per 1,000 env steps.

    python benchmarks/grounds.py --run out/plaid/stages/distill_gaps-s0-<key> --json
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.physics.ground import GROUNDS
from plaid.physics.terrain import PAPER_TERRAINS
from plaid.train.runner import load_policy

from _report import emit


class Timed:
    """An env on one ground, its step timed, its box layings counted."""

    def __init__(self, config: EnvConfig, envs: int, threads: int, seed: int):
        self.env = BipedVectorEnv(envs, config, num_threads=threads, seed=seed)
        self.obs, _ = self.env.reset(seed=seed)
        self.seconds, self.steps, self.laid = 0.0, 0, 0
        boxes = self.env.bank.boxes
        if boxes is not None:  # count each laying
            lay = boxes.lay

            def counted(i, centre):
                self.laid += 1
                return lay(i, centre)

            boxes.lay = counted

    def run(self, act, steps: int, rng: np.random.Generator) -> None:
        for _ in range(steps):
            actions = act(self.obs) if act else rng.uniform(-0.3, 0.3, (self.env.num_envs, 11))
            start = time.perf_counter()
            self.obs, *_ = self.env.step(actions)
            self.seconds += time.perf_counter() - start
            self.steps += self.env.num_envs


def measure(config: EnvConfig, act, envs: int, threads: int, blocks: int, steps: int,
            seed: int) -> dict:
    sides = {g: Timed(dataclasses.replace(config, ground=g), envs, threads, seed)
             for g in GROUNDS}
    rngs = {g: np.random.default_rng(seed) for g in GROUNDS}
    for side, rng in zip(sides.values(), rngs.values()):  # warm up
        side.run(act, 3, rng)
        side.seconds = side.steps = side.laid = 0
    for _ in range(blocks):
        for g, side in sides.items():
            side.run(act, steps, rngs[g])
    out = {f"{g}_steps_per_s": round(s.steps / s.seconds, 1) for g, s in sides.items()}
    out["speedup"] = round(sides["heightfield"].seconds / sides["boxes"].seconds
                           * sides["boxes"].steps / sides["heightfield"].steps, 3)
    out["layings_per_1000_steps"] = round(1000 * sides["boxes"].laid / sides["boxes"].steps, 1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", help="run or stage directory whose policy acts (default: small "
                        "random actions)")
    parser.add_argument("--tasks", nargs="+", default=list(PAPER_TERRAINS))
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--threads", type=int, default=0, help="0: all cores")
    parser.add_argument("--blocks", type=int, default=10)
    parser.add_argument("--steps", type=int, default=20, help="env steps per block")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    torch.set_num_threads(1)
    act, config = None, EnvConfig()
    if args.run:
        act, train = load_policy(args.run)
        config = dataclasses.replace(train.env_config.for_evaluation(), terrain_params={})
    result = {}
    for task in args.tasks:
        task_config = dataclasses.replace(config, terrain=task)
        result[task] = measure(task_config, act, args.envs, args.threads, args.blocks,
                               args.steps, args.seed)
    speedups = [r["speedup"] for r in result.values()]
    result.update(speedup_geomean=round(float(np.exp(np.mean(np.log(speedups)))), 3),
                  policy=args.run or "random", envs=args.envs, blocks=args.blocks,
                  steps_per_block=args.steps, substeps=config.substeps,
                  ground_boxes=config.ground_boxes)
    emit(result, args.json)


if __name__ == "__main__":
    main()
