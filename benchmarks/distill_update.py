"""A distillation update with and without the critic's passes, measured in the same run.

Builds the learner of a distillation stage of a preset (by default the main job's last,
``plaid``'s ``distill_gaps``: its tasks and task weights over its envs, its ``distill`` config,
sighted nets of its shapes), with experts and a student of fresh weights, feeds it rollouts of
made-up observations (the time of an update does not depend on the numbers) and times
``--updates`` updates each way, alternating: ``value_coef`` as the stage has it and 0 (the
critic not distilled: no value labels, forward or backward passes). Both learners start from
the same weights and see the same rollouts, so it also reports whether their policies end equal
to the last bit, as ``Distill`` promises.

    python benchmarks/distill_update.py --json
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch

from plaid.algos.distill import Distill
from plaid.config import ConfigError
from plaid.experiment.config import load_experiment
from plaid.experiment.plan import plan, stage_config
from plaid.networks import build_policy, build_value
from plaid.task.observations import OBS_SIZE

from _report import emit


def learner(config, value_coef: float, seed: int) -> Distill:
    """The stage's ``Distill`` with fresh experts and student (the same for the same seed)."""
    torch.manual_seed(seed)
    tasks = config.all_tasks
    experts = {t: (build_policy(config.net), build_value(config.net)) for t in tasks}
    dcfg = dataclasses.replace(config.distill, value_coef=value_coef)
    return Distill(build_policy(config.net), build_value(config.net), experts,
                   config.env_tasks(), dcfg, config.num_envs, seed=seed)


def rollout(algo: Distill, rng: np.random.Generator) -> None:
    for _ in range(algo.config.num_steps):
        algo.act(rng.standard_normal((algo.num_envs, OBS_SIZE)).astype(np.float32))
        algo.process_env_step(None, None, None, None, None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="plaid")
    parser.add_argument("--stage", default="distill_gaps")
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2, help="torch threads (the trainer's)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    experiment = load_experiment(args.preset)
    stages = {s.name: s for s in plan("plaid", experiment)}
    if stages.get(args.stage) is None or stages[args.stage].role != "distill":
        names = [n for n, s in stages.items() if s.role == "distill"]
        raise ConfigError(f"--stage {args.stage!r}: not a distillation stage of {args.preset} "
                          f"({', '.join(names)})")
    stage = stages[args.stage]  # the experts here are fresh nets; the config names none
    config = stage_config(stage, 0, experiment, experts={t: "-" for t in stage.tasks})
    coef = config.distill.value_coef or 1.0  # the critic distilled at the stage's weight
    torch.set_num_threads(args.threads)
    algos = {"critic": learner(config, coef, 0), "no_critic": learner(config, 0.0, 0)}
    rngs = {k: np.random.default_rng(1) for k in algos}
    seconds = {k: 0.0 for k in algos}
    for _ in range(args.updates + 1):  # the first update of each is a warm-up, not timed
        for k, algo in algos.items():
            rollout(algo, rngs[k])
            start = time.perf_counter()
            algo.update()
            if algo.updates > 1:
                seconds[k] += time.perf_counter() - start
    a, b = (algos[k].policy.state_dict() for k in ("critic", "no_critic"))
    dcfg = config.distill
    emit({"preset": args.preset, "stage": args.stage, "num_envs": config.num_envs,
          "samples_per_update": config.num_envs * dcfg.num_steps, "epochs": dcfg.epochs,
          "minibatch_size": dcfg.minibatch_size, "hidden": list(config.net.hidden),
          "stage_value_coef": config.distill.value_coef, "updates": args.updates,
          "seconds_per_update": {k: round(v / args.updates, 3) for k, v in seconds.items()},
          "ratio": seconds["no_critic"] / seconds["critic"],
          "policy_equal": all(torch.equal(a[k], b[k]) for k in a)}, args.json)


if __name__ == "__main__":
    main()
