"""Minutes of training until the biped walks: the default PPO on flat ground, from scratch.

Trains ``plaid``'s default configuration (PPO, the paper's 512 x 256 networks, 64 envs) and
evaluates every ``--eval-every`` env steps on 10 episodes of 100 s (fixed terrains, mean
actions). ``reached`` is true once an evaluation scores >= 0.75 with no fall in any episode;
``minutes`` is the training time until then (evaluation time excluded, reported apart).

    python benchmarks/time_to_walk.py --json
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time

from plaid.config import apply_overrides
from plaid.train.runner import TrainConfig, Trainer

from _report import emit


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-minutes", type=float, default=10.0, help="give up after this")
    parser.add_argument("--eval-every", type=int, default=100_000, help="env steps")
    parser.add_argument("--score", type=float, default=0.75)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="run directory (default: a temp dir)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="TrainConfig override, e.g. --set env.action_mode=absolute")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    config = apply_overrides(
        dataclasses.replace(TrainConfig(), seed=args.seed, minutes=args.max_minutes,
                            total_steps=10**9, eval_every=args.eval_every, eval_episodes=10,
                            eval_seconds=100.0),
        args.overrides,
    )
    out = args.out or tempfile.mkdtemp(prefix="time_to_walk_")
    trainer = Trainer(config, out)
    curve = []

    def walked(result: dict) -> bool:
        curve.append({"minutes": round(result["minutes"], 3), "steps": result["steps"],
                      "score": round(result["score"], 4), "fall_rate": result["fall_rate"]})
        return result["score"] >= args.score and result["fall_rate"] == 0.0

    start = time.perf_counter()
    summary = trainer.run(progress=not args.json, stop_when=walked)
    last = trainer.state.last_eval or {}
    reached = bool(curve) and curve[-1]["score"] >= args.score and curve[-1]["fall_rate"] == 0
    result = {
        "reached": reached,
        "minutes": summary["minutes"],
        "env_steps": summary["steps"],
        "score": last.get("score"),
        "fall_rate": last.get("fall_rate"),
        "speed": last.get("speed"),
        "eval_minutes": summary["eval_minutes"],
        "wall_minutes": round((time.perf_counter() - start) / 60.0, 3),
        "steps_per_s": summary["steps_per_s"],
        "action_mode": config.env.action_mode,
        "substeps": config.env.substeps,
        "hidden": list(config.net.hidden),
        "curve": curve,
        "run": out,
    }
    emit(result, args.json)


if __name__ == "__main__":
    main()
