"""Time to success of one transfer stage under settings variants, all from the same start.

Takes a stage's ``config.yaml`` (a ``tl_*`` stage of an experiment: its task, its start
``init``, its budget) and trains it once per variant, one after the other, each evaluated every
``--eval-every`` env steps on ``--episodes`` episodes of 100 s (the stage's own evaluation
seed). A variant has *learned* at the first evaluation whose success reaches ``--success`` with
falls at most ``--falls`` (or, with ``--distance``, whose mean distance reaches that many metres
with those falls: the incline, where 100 s at its pace cover less than the success distance).
Reports, per variant, the training minutes and env steps until then (evaluation excluded), or
``null`` when the variant's budget ran out first, and its curve.

A first crossing on a few episodes is partly luck, so two options judge a variant on more:
``--to-budget`` trains every variant to its whole budget (the first crossing is still
reported) and gives the mean success of its evaluations from ``--late-from`` env steps on;
``--score-episodes N`` scores each variant's last policy on N episodes of the task's paper
terrains (``--score-seed``, the main job's scoring seed by default), as ``plaid eval`` would.

    python benchmarks/transfer_sweep.py out/plaid/stages/tl_steps-s0-<key>/config.yaml \\
        --variant base: --variant lr1e-3:ppo.lr=1e-3 --variant envs128:num_envs=128 --json

Run it from the experiment's working directory (the stage's ``init`` is a path relative to it).
One variant at a time: the minutes are only comparable on a quiet machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

from plaid.config import apply_overrides, load_yaml
from plaid.train.runner import TrainConfig, Trainer

from _report import emit


def parse_variant(text: str) -> tuple[str, list[str]]:
    """``"name:a=1,b.c=2"`` -> ``("name", ["a=1", "b.c=2"])``; ``"base:"`` has no overrides."""
    name, sep, rest = text.partition(":")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--variant {text!r}: expected NAME:key=value,... "
                                         f"(NAME: for the stage as it is)")
    return name, [part for part in rest.split(",") if part]


def run_variant(config: TrainConfig, args, out: Path) -> dict:
    trainer = Trainer(config, out)
    curve: list[dict] = []

    def learned(result: dict) -> bool:
        curve.append({"steps": result["steps"], "minutes": round(result["minutes"], 3),
                      "success": result["success"], "fall_rate": result["fall_rate"],
                      "distance": round(result["distance"], 1)})
        return met(curve[-1], args) and not args.to_budget

    summary = trainer.run(progress=not args.json, stop_when=learned)
    first = next((point for point in curve if met(point, args)), None)
    result = {"learned": first is not None,
              "minutes_to_learn": first["minutes"] if first else None,
              "steps_to_learn": first["steps"] if first else None,
              "train_minutes": summary["minutes"], "steps_per_s": summary["steps_per_s"],
              "curve": curve}
    if args.to_budget:
        result["late_success"] = late_success(curve, args.late_from)
    if args.score_episodes:
        result["score"] = score(out, config, args)
    return result


def late_success(curve: list[dict], start: int) -> float | None:
    """Mean success of the evaluations at ``start`` env steps or later (None if there are
    none)."""
    late = [point["success"] for point in curve if point["steps"] >= start]
    return round(sum(late) / len(late), 4) if late else None


def score(run: Path, config: TrainConfig, args) -> dict:
    """The run's last policy on ``--score-episodes`` episodes of its task's paper terrains."""
    from plaid.train.evaluate import Evaluator
    from plaid.train.runner import load_policy

    act, _ = load_policy(run, "latest")
    env_config = dataclasses.replace(config.env_config, terrain=config.task, terrain_params={})
    result = Evaluator(env_config, config.task, args.score_episodes, 100.0, args.score_seed)(act)
    return {key: result[key] for key in ("episodes", "success", "fall_rate", "distance", "score")}


def met(point: dict, args) -> bool:
    """Whether an evaluation meets the criterion: falls at most ``--falls`` and success (or,
    with ``--distance``, mean distance) at least the bar."""
    if point["fall_rate"] > args.falls:
        return False
    if args.distance is not None:
        return point["distance"] >= args.distance
    return point["success"] >= args.success


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path, help="a transfer stage's config.yaml")
    parser.add_argument("--variant", dest="variants", action="append", type=parse_variant,
                        required=True, help="NAME:key=value,... (TrainConfig overrides)")
    parser.add_argument("--eval-every", type=int, default=204_800, help="env steps")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--success", type=float, default=0.9)
    parser.add_argument("--falls", type=float, default=0.1)
    parser.add_argument("--distance", type=float, default=None,
                        help="learned by mean distance (m) instead of success")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="budget of every variant (default: the stage's own)")
    parser.add_argument("--to-budget", action="store_true",
                        help="train every variant to its budget, not only until it has learned")
    parser.add_argument("--late-from", type=int, default=0,
                        help="with --to-budget: late_success averages the evaluations from here")
    parser.add_argument("--score-episodes", type=int, default=0,
                        help="score each variant's last policy on this many episodes (0: not)")
    parser.add_argument("--score-seed", type=int, default=2000)
    parser.add_argument("--out", type=Path, default=None, help="parent of the variants' runs")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    base = load_yaml(args.config, TrainConfig)
    base = dataclasses.replace(base, eval_every=args.eval_every, eval_episodes=args.episodes,
                               stop_success=0.0,
                               total_steps=args.max_steps or base.total_steps)
    out = args.out or Path(tempfile.mkdtemp(prefix="transfer_sweep_"))
    result = {"stage_config": str(args.config), "task": ",".join(base.all_tasks),
              "eval_every": args.eval_every, "episodes": args.episodes,
              "criterion": (f"distance >= {args.distance} m" if args.distance is not None
                            else f"success >= {args.success}") + f", falls <= {args.falls}",
              "variants": {}}
    for name, overrides in args.variants:
        config = apply_overrides(base, overrides)
        result["variants"][name] = {"overrides": overrides,
                                    **run_variant(config, args, out / name)}
    emit(result, args.json)


if __name__ == "__main__":
    main()
