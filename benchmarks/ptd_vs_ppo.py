"""The paper's positive-TD actor-critic against PPO on flat ground, at equal wall-clock.

Each learner trains from scratch for ``--minutes`` of training time (evaluation excluded) with
its default settings and the paper's 512 x 256 networks, evaluated every ``--eval-every`` env
steps on 5 episodes of 100 s. Prints both curves as one JSON line and draws them
(``--figure``, default docs/img/ptd_vs_ppo.png).

    python benchmarks/ptd_vs_ppo.py --json
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import tempfile
from pathlib import Path

from plaid.train.runner import TrainConfig, Trainer
from plaid.viz.plots import learning_curves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--eval-every", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--figure", default="docs/img/ptd_vs_ppo.png")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    root = Path(tempfile.mkdtemp(prefix="ptd_vs_ppo_"))
    result: dict = {"minutes": args.minutes}
    runs = []
    for algo in ("ppo", "ptd"):
        config = dataclasses.replace(TrainConfig(), algo=algo, seed=args.seed,
                                     minutes=args.minutes, total_steps=10**9,
                                     eval_every=args.eval_every, eval_episodes=5)
        out = root / algo
        summary = Trainer(config, out).run(progress=not args.json)
        with (out / "eval.csv").open() as f:
            curve = [{"minutes": round(float(r["minutes"]), 3), "steps": int(r["steps"]),
                      "score": round(float(r["score"]), 4), "fall_rate": float(r["fall_rate"])}
                     for r in csv.DictReader(f)]
        result[algo] = {"final_score": summary["score"], "best_score": summary["best_score"],
                        "env_steps": summary["steps"], "steps_per_s": summary["steps_per_s"],
                        "curve": curve}
        runs.append(out)
    if args.figure:
        learning_curves(runs, args.figure, ["PPO", "positive TD (paper)"],
                        title=f"flat ground, {args.minutes:g} training minutes each")
        result["figure"] = args.figure
    if args.json:
        print(json.dumps(result))
    else:
        print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
