"""The paper's positive-TD actor-critic against PPO, each with residual and absolute actions.

Four runs, each from scratch on flat ground for ``--minutes`` of training time (evaluation
excluded), with its learner's defaults and the paper's 512 x 256 networks: ``ptd_residual``,
``ptd_absolute``, ``ppo_residual`` and ``ppo_absolute`` (``--only`` runs a subset). Each is
evaluated every ``--eval-every`` env steps on ``--eval-episodes`` episodes of 100 s. Per run:
``minutes_to_walk``, the training minutes of the first evaluation with success >= 0.9 (null if
none); ``worst_after_walk``, the lowest success of every later evaluation (null if none);
``final_success``; ``steps_per_s``; and the curve (minutes, steps, success, fall rate,
distance, score of each evaluation). Prints one JSON line keyed by run and draws success against
training minutes (``--figure``). Wall time is about the runs' minutes plus a third for the
evaluations (the defaults: about 80 minutes on 2 cores).

    python benchmarks/ptd_vs_ppo.py --json [--minutes 15] [--eval-every 100000]
        [--eval-episodes 10] [--seed 0] [--only ptd_residual,ptd_absolute]
        [--set ptd.actor_lr=1e-3 ...] [--figure docs/img/ptd_vs_ppo.png]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import sys
import tempfile
from pathlib import Path
from typing import Mapping, Sequence

from plaid.config import ConfigError, apply_overrides
from plaid.train.config import TrainConfig

RUNS: dict[str, tuple[str, str]] = {
    "ptd_residual": ("ptd", "residual"),
    "ptd_absolute": ("ptd", "absolute"),
    "ppo_residual": ("ppo", "residual"),
    "ppo_absolute": ("ppo", "absolute"),
}
"""Run key -> (learner, action mode)."""

WALK_SUCCESS = 0.9
"""An evaluation with at least this success is a walk."""

CURVE_COLUMNS = ("minutes", "steps", "success", "fall_rate", "distance", "score")
"""The eval.csv columns kept in each run's curve."""

FIXED = ("algo", "env.action_mode")
"""Fields each run sets itself (pick the runs with --only)."""


def summarise(rows: Sequence[Mapping[str, float]], walk: float = WALK_SUCCESS) -> dict:
    """``minutes_to_walk``: the ``minutes`` of the first row whose ``success`` is at least
    ``walk``, or None; ``worst_after_walk``: the lowest success of the rows after that one, or
    None (no walk, or no row after it); ``final_success``: the last row's success, or None
    (no rows). ``rows`` are evaluations in order, as in eval.csv."""
    first = next((i for i, r in enumerate(rows) if float(r["success"]) >= walk), None)
    later = [float(r["success"]) for r in rows[first + 1:]] if first is not None else []
    return {
        "minutes_to_walk": float(rows[first]["minutes"]) if first is not None else None,
        "worst_after_walk": min(later) if later else None,
        "final_success": float(rows[-1]["success"]) if rows else None,
    }


def read_curve(path: str | Path) -> list[dict]:
    """The evaluations of a run's eval.csv: :data:`CURVE_COLUMNS` of each row, rounded."""
    with open(path, newline="") as f:
        return [{k: int(float(r[k])) if k == "steps" else round(float(r[k]), 4)
                 for k in CURVE_COLUMNS} for r in csv.DictReader(f)]


def run_configs(keys: Sequence[str], minutes: float, eval_every: int, eval_episodes: int,
                seed: int, overrides: Sequence[str] = ()) -> dict[str, TrainConfig]:
    """The training config of each run: the trainer's defaults on flat, the run's learner and
    action mode, a budget of ``minutes`` of training, then ``overrides`` (``--set``)."""
    for item in overrides:
        key = item.split("=", 1)[0].strip()
        if key in FIXED:
            raise ConfigError(f"--set {key}: each run sets its own {key} (choose runs with "
                              f"--only {','.join(RUNS)})")
    configs = {}
    for key in keys:
        algo, mode = RUNS[key]
        base = TrainConfig()
        fields = {"task": "flat", "algo": algo, "seed": seed, "minutes": minutes,
                  "total_steps": 10**9, "eval_every": eval_every,
                  "eval_episodes": eval_episodes, "eval_seconds": 100.0,
                  "env": dataclasses.replace(base.env, action_mode=mode)}
        configs[key] = apply_overrides(base, list(overrides), fields)
    return configs


def draw(results: Mapping[str, dict], path: str | Path, title: str) -> Path:
    """Success against training minutes, one line per run (PTD blue, PPO orange; residual
    solid, absolute dashed), the walk threshold dotted. Written atomically as PNG."""
    from matplotlib.figure import Figure  # no pyplot: no global state, nothing to close

    from plaid.io import atomic_path

    colors = {"ptd": "tab:blue", "ppo": "tab:orange"}
    styles = {"residual": "-", "absolute": "--"}
    fig = Figure(figsize=(6.4, 3.8), dpi=110, layout="tight")
    ax = fig.subplots()
    for key, result in results.items():
        algo, mode = RUNS[key]
        curve = result["curve"]
        ax.plot([r["minutes"] for r in curve], [r["success"] for r in curve], styles[mode],
                color=colors[algo], marker="o", ms=3, label=f"{algo.upper()}, {mode} actions")
    ax.axhline(WALK_SUCCESS, color="grey", lw=0.8, ls=":", label=f"walks: {WALK_SUCCESS:g}")
    ax.set(xlabel="training minutes (2 cores)", ylabel="success (80 m in 100 s, no fall)",
           ylim=(-0.03, 1.03), title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return Path(path)


def table(results: Mapping[str, dict]) -> str:
    """The runs' summaries as an aligned table, for people (``-`` for null)."""
    def cell(v) -> str:
        return "-" if v is None else f"{v:.2f}"

    lines = [f"{'run':<14} {'walked at (min)':>15} {'worst after':>11} {'final':>6} "
             f"{'steps/s':>8}"]
    for key, r in results.items():
        lines.append(f"{key:<14} {cell(r['minutes_to_walk']):>15} "
                     f"{cell(r['worst_after_walk']):>11} {cell(r['final_success']):>6} "
                     f"{r['steps_per_s']:>8.0f}")
    return "\n".join(lines)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=15.0,
                        help="training minutes of each run (default: %(default)s)")
    parser.add_argument("--eval-every", type=int, default=100_000,
                        help="env steps between evaluations (default: %(default)s)")
    parser.add_argument("--eval-episodes", type=int, default=10,
                        help="episodes of 100 s per evaluation (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", default=",".join(RUNS),
                        help="comma-separated runs of %(default)s")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="TrainConfig override for every run, e.g. --set ptd.actor_lr=1e-3")
    parser.add_argument("--figure", default="docs/img/ptd_vs_ppo.png",
                        help="success curves (PNG; empty: none; default: %(default)s)")
    parser.add_argument("--json", action="store_true", help="one JSON line, no progress bars")
    args = parser.parse_args(argv)
    args.keys = [k.strip() for k in args.only.split(",") if k.strip()]
    unknown = [k for k in args.keys if k not in RUNS]
    if unknown or not args.keys or len(set(args.keys)) != len(args.keys):
        parser.error(f"--only {args.only!r}: expected distinct runs of {', '.join(RUNS)}")
    if not args.minutes > 0:
        parser.error(f"--minutes must be > 0, got {args.minutes}")
    try:
        args.configs = run_configs(args.keys, args.minutes, args.eval_every,
                                   args.eval_episodes, args.seed, args.overrides)
    except (ConfigError, ValueError) as err:
        parser.error(str(err))
    return args


def main(argv: Sequence[str] | None = None) -> None:
    args = parse_args(argv)  # every config checked before any run starts
    from plaid.train.runner import Trainer

    root = Path(tempfile.mkdtemp(prefix="ptd_vs_ppo_"))
    results: dict[str, dict] = {}
    for key, config in args.configs.items():
        out = root / key
        summary = Trainer(config, out).run(progress=not args.json)
        curve = read_curve(out / "eval.csv")
        results[key] = {**summarise(curve), "steps_per_s": summary["steps_per_s"],
                        "env_steps": summary["steps"], "budget_minutes": args.minutes,
                        "curve": curve, "run": str(out)}
    if args.figure:
        draw(results, args.figure, f"flat ground from scratch, seed {args.seed}, "
                                   f"{args.minutes:g} training minutes each")
        print(f"figure: {args.figure}", file=sys.stderr)
    print(json.dumps(results) if args.json else table(results), flush=True)


if __name__ == "__main__":
    main()
