"""The env's Python per step: ``BipedVectorEnv.step`` around its physics, with a policy acting.

An env of each ``--envs`` size on the config of ``--run``'s stage (the training env's, or with
``--evaluation`` the evaluation env's: no curriculum, no stall rule, no training reward) steps
``--steps`` times with the run's mean actions. ``env.step`` and ``BatchPhysics.step`` (the
batch's substeps and their failure checks) are timed; the policy's call is not. Reports, per
size, milliseconds per step of the env's Python (the difference) and of the physics.

    python benchmarks/env_python.py --run out/plaid/stages/tl_gaps-s0-<key> --json
"""

from __future__ import annotations

import argparse

import torch

from plaid.envs.vector import BipedVectorEnv
from plaid.train.runner import load_policy

from _report import emit, timed


def env_python(act, env_config, num_envs: int, steps: int, seed: int) -> dict:
    """Milliseconds per step of an env of ``num_envs`` acting with ``act``: its Python, its
    physics."""
    env = BipedVectorEnv(num_envs, env_config, seed=seed)
    seconds = {"env": 0.0, "physics": 0.0}
    env.physics.step = timed(seconds, "physics", env.physics.step)
    step = timed(seconds, "env", env.step)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = step(act(obs))
    return {"python_ms": round(1e3 * (seconds["env"] - seconds["physics"]) / steps, 3),
            "physics_ms": round(1e3 * seconds["physics"] / steps, 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="run or stage directory, or checkpoint")
    parser.add_argument("--envs", type=int, nargs="+", default=[5, 64])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--evaluation", action="store_true",
                        help="the evaluation env's config, not the training env's")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.steps < 1 or min(args.envs) < 1:
        parser.error("--steps and every --envs must be >= 1")
    torch.set_num_threads(1)  # as the trainer's rollouts: mujoco.batch has the cores
    act, train = load_policy(args.run)
    config = train.env_config.for_evaluation() if args.evaluation else train.env_config
    emit({"run": args.run, "evaluation": args.evaluation, "steps": args.steps,
          **{f"n{n}": env_python(act, config, n, args.steps, args.seed) for n in args.envs}},
         args.json)


if __name__ == "__main__":
    main()
