"""Would a rollout gain by stepping half of its envs while Python works on the other half?

While the trainer's Python runs (observations, reward, the policy), ``mujoco.batch``'s threads
wait, so one of two cores idles. Overlapping them needs the physics of each half of the envs
stepped from its own Python thread (``Batch.step`` releases the GIL). This measures the physics
alone of the same recorded biped states (an env of ``--envs`` bipeds under small random
actions, with its resets), stepped three ways, in alternating blocks so that the machine's
noise falls on all alike:

* ``one_batch``: one batch of every env on ``--threads`` pool threads (what the env does);
* ``two_batches_two_python_threads``: two batches of half the envs, one pool thread each,
  stepped at once from two Python threads (what an overlapping rollout needs);
* ``one_batch_one_thread``: one batch on one thread (the single-core reference).

``overlap_ratio`` = the second's env steps per second over the first's: an overlapping rollout
can gain only where the Python it hides is worth more than what the physics loses.

    python benchmarks/physics_threads.py --json
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ThreadPoolExecutor

import mujoco
import mujoco.batch
import numpy as np

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv

from _report import emit


def record_states(num_envs: int, steps: int, seed: int) -> tuple[list, np.ndarray, np.ndarray]:
    """The env's models, and its physics state and controls before each of ``steps`` steps."""
    env = BipedVectorEnv(num_envs, EnvConfig(), seed=seed)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    states = np.empty((steps,) + env.batch.state.shape)
    ctrls = np.empty((steps,) + env.physics.ctrl.shape)
    for k in range(steps):
        states[k] = env.batch.state
        env.step(rng.uniform(-0.3, 0.3, (num_envs, 11)))
        ctrls[k] = env.physics.ctrl  # this step's PD targets (an env that reset at it: its
        # new episode's first, which is work of the same kind for the timing)
    return env.models, states, ctrls


class Stepper:
    """``groups`` batches splitting the envs, each ``threads`` pool threads; with several
    groups each batch is stepped from its own Python thread (the caller's and kept workers'),
    all at once."""

    def __init__(self, models: list, groups: int, threads: int, substeps: int):
        n = len(models) // groups
        self.parts = [slice(g * n, (g + 1) * n) for g in range(groups)]
        self.batches = []
        for part in self.parts:
            batch = mujoco.batch.Batch(models[part][0], n, threads, persistent=True)
            batch.set_models(models[part])
            self.batches.append(batch)
        self.ctrls = [batch.bind("ctrl") for batch in self.batches]
        self.substeps = substeps
        self.pool = ThreadPoolExecutor(groups - 1) if groups > 1 else None  # kept: no start-up

    def _step(self, g: int) -> None:
        self.batches[g].step(nstep=self.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)

    def timed_step(self, state: np.ndarray, ctrl: np.ndarray) -> float:
        for batch, bound, part in zip(self.batches, self.ctrls, self.parts):
            batch.state[:] = state[part]
            bound[:] = ctrl[part]
        start = time.perf_counter()
        if len(self.batches) == 1:
            self._step(0)
        else:
            others = [self.pool.submit(self._step, g) for g in range(1, len(self.batches))]
            self._step(0)
            for other in others:
                other.result()
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=100, help="recorded states")
    parser.add_argument("--rounds", type=int, default=3, help="passes over the states")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.envs < 2 or args.envs % 2:
        parser.error(f"--envs must be even and >= 2, got {args.envs}")

    substeps = EnvConfig().substeps
    models, states, ctrls = record_states(args.envs, args.steps, args.seed)
    ways = {"one_batch": Stepper(models, 1, args.threads, substeps),
            "two_batches_two_python_threads": Stepper(models, 2, 1, substeps),
            "one_batch_one_thread": Stepper(models, 1, 1, substeps)}
    seconds = dict.fromkeys(ways, 0.0)
    for _ in range(args.rounds):
        for k in range(0, args.steps, 10):  # blocks of 10 steps, each way in turn
            for name, stepper in ways.items():
                for j in range(k, min(k + 10, args.steps)):
                    seconds[name] += stepper.timed_step(states[j], ctrls[j])
    total = args.rounds * args.steps * args.envs
    rates = {name: total / s for name, s in seconds.items()}
    result = {f"{name}_steps_per_s": round(rate, 1) for name, rate in rates.items()}
    result.update(
        overlap_ratio=rates["two_batches_two_python_threads"] / rates["one_batch"],
        threads_speedup=rates["one_batch"] / rates["one_batch_one_thread"],
        envs=args.envs, threads=args.threads, substeps=substeps,
        states=args.steps, rounds=args.rounds)
    emit(result, args.json)


if __name__ == "__main__":
    main()
