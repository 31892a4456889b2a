"""The same tiny grid on the local backend and on a local Ray instance: Ray's overhead.

Runs PLAiD, MultiTasker and TL-Only over flat and incline with small stages (64 envs, a few
updates each, 10 s evaluations), once on the local backend and once on a local Ray instance,
each into a fresh directory, both running cores / ``--cpus-per-stage`` stages at once with
``--cpus-per-stage`` threads each (the thread count changes PyTorch's summation order, so equal
threads are what makes equal results possible). Prints the wall-clock of each, their ratio (``ray_over_local``),
``same_results`` (every stage's scores identical on both) and each stage's minutes on the local
backend (the numbers behind the cost estimate in docs/CLUSTER.md).

    python benchmarks/grid_backends.py --json
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from plaid.config import from_dict
from plaid.experiment.config import ExperimentConfig
from plaid.experiment.grid import build_grid
from plaid.experiment.scheduler import run_grid
from plaid.experiment.stage import read_result

from _report import emit

METHODS = ["plaid", "multitasker", "tl-only"]


def tiny_config(steps: int) -> ExperimentConfig:
    budget = {"steps": steps}
    return from_dict(ExperimentConfig, {
        "tasks": ["flat", "incline"], "first": budget, "transfer": budget, "multitask": budget,
        "distill": budget,
        "train": {"num_envs": 64, "ppo": {"num_steps": 32}, "net": {"hidden": [128, 64]},
                  "eval_every": 0, "eval_episodes": 4, "eval_seconds": 10.0,
                  "distill": {"num_steps": 32, "anneal_updates": 2}},
        "evaluation": {"episodes": 4, "seconds": 10.0},
    })


def stage_scores(out: Path) -> dict:
    return {d.name: read_result(d)["scores"] for d in sorted((out / "stages").iterdir())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4 * 64 * 32, help="env steps per stage")
    parser.add_argument("--cpus-per-stage", type=int, default=1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from plaid.experiment.ray_backend import RayBackend

    config = tiny_config(args.steps)
    workers = max(1, (os.cpu_count() or 1) // args.cpus_per_stage)
    quiet = lambda _: None  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        local_dir, ray_dir = Path(tmp) / "local", Path(tmp) / "ray"
        start = time.perf_counter()
        # as many stages at once as Ray runs, with the same threads each: the same arithmetic
        local = run_grid(build_grid(config, local_dir, METHODS, [0]), workers=workers,
                         progress=False, log=quiet)
        local_s = time.perf_counter() - start
        start = time.perf_counter()
        backend = RayBackend(config.evaluation, cpus_per_stage=args.cpus_per_stage)
        ray_ready_s = time.perf_counter() - start
        on_ray = run_grid(build_grid(config, ray_dir, METHODS, [0]), log=quiet, backend=backend)
        ray_s = time.perf_counter() - start
        stage_minutes = {read_result(d)["stage"]: read_result(d)["wall_minutes"]
                         for d in sorted((local_dir / "stages").iterdir())}
        result = {
            "stages": len(local.ran),
            "local_s": round(local_s, 1),
            "ray_s": round(ray_s, 1),
            "ray_start_s": round(ray_ready_s, 1),
            "ray_over_local": round(ray_s / local_s, 3),
            "same_results": local.ok and on_ray.ok and stage_scores(local_dir) == stage_scores(ray_dir),
            "cpus_per_stage": args.cpus_per_stage,
            "stages_at_once": workers,
            "steps_per_stage": args.steps,
            "local_stage_minutes": stage_minutes,
        }
    emit(result, args.json)


if __name__ == "__main__":
    main()
