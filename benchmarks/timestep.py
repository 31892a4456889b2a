"""Choosing the physics timestep: stability and speed of the env at several substep counts.

For each number of physics substeps per 1/30 s action (timestep 1 / (30 * substeps)):

* ``stand_ok``: the biped holds its standing pose for 10 s (no fall, no warning, finite state);
* ``physics_errors_per_1000``: physics failures (MuJoCo warnings, non-finite or runaway state)
  per 1000 env steps under uniformly random actions in [-1, 1], the harshest input;
* ``track_seconds``: mean time before a fall when the PD targets simply follow the clip from
  the clip's state (an open-loop imitation, no learning): how faithfully the physics plays the
  motion at that timestep;
* ``env_steps_per_s``: full env throughput at 64 envs.

    python benchmarks/timestep.py --json
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.physics.biped import BipedIndex, build_model
from plaid.physics.terrain import TerrainGrid

from _report import emit


def stands(substeps: int) -> bool:
    model = build_model(TerrainGrid(), substeps)
    data = mujoco.MjData(model)
    index = BipedIndex.of(model)
    data.ctrl[:] = np.clip(0.0, model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])
    for _ in range(int(10.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        if data.sensordata[index.fall_sensor].any():
            return False
    warnings = sum(w.number for w in data.warning)
    return bool(warnings == 0 and np.isfinite(data.qpos).all() and data.xpos[1, 2] > 0.8)


def random_actions(substeps: int, num_envs: int, steps: int, seed: int) -> tuple[float, float]:
    env = BipedVectorEnv(num_envs, EnvConfig(substeps=substeps), seed=seed)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, (num_envs, 11)))
    elapsed = time.perf_counter() - start
    return 1000.0 * env.physics_errors / (num_envs * steps), num_envs * steps / elapsed


def tracking(substeps: int, num_envs: int, seed: int, seconds: float = 10.0) -> float:
    env = BipedVectorEnv(num_envs, EnvConfig(substeps=substeps, episode_seconds=seconds),
                         seed=seed)
    env.reset(seed=seed)
    lengths = np.zeros(num_envs)
    alive = np.ones(num_envs, dtype=bool)
    for _ in range(env.config.max_episode_steps):
        ref, _, _ = env._gait_table.lookup(env.phase())
        actions = np.clip((ref - env._ctrl_mid) / env._ctrl_half, -1, 1)
        _, _, terminated, truncated, _ = env.step(actions)
        lengths += alive
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    return float(lengths.mean() * env.config.control_dt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--substeps", type=int, nargs="+", default=[7, 10, 12, 16, 20])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = {"num_envs": args.num_envs, "default_substeps": EnvConfig().substeps}
    for n in args.substeps:
        errors, speed = random_actions(n, args.num_envs, args.steps, args.seed)
        result[f"substeps_{n}"] = {
            "timestep_ms": round(1000.0 / (30 * n), 3),
            "stand_ok": stands(n),
            "physics_errors_per_1000": round(errors, 3),
            "track_seconds": round(tracking(n, 16, args.seed), 3),
            "env_steps_per_s": round(speed, 1),
        }
    emit(result, args.json)


if __name__ == "__main__":
    main()
