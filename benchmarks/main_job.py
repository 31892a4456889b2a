"""Where the main job's time goes: per stage, training against evaluation and scoring.

Reads a finished ``plaid run`` (or any experiment) directory, by default ``out/plaid``: every
stage's ``result.json`` through ``grid.json``. Reports the stages' minutes, each stage's
training, evaluation and scoring minutes, and evaluation + scoring as a share of the total.
With ``--throughput`` it also runs ``benchmarks/train_throughput.py``'s measurement in the same
process for the training / physics-floor ratio (about a minute; run it on a quiet machine).
With ``--plot PATH`` it also draws the stages' minutes as a PNG: a bar per stage, in the order
they ran, split into training, training evaluations and scoring, each labelled with its
minutes and why it stopped (``learned`` or ``budget``).

    python benchmarks/main_job.py --out out/plaid --throughput --json
    python benchmarks/main_job.py --out out/plaid --plot docs/img/main_job_minutes.png
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from _report import emit

#: The parts of a stage's minutes, as :func:`stage_times`'s keys, and their colours.
PARTS = (("train_minutes", "training", "tab:blue"),
         ("eval_minutes", "training evaluations", "tab:orange"),
         ("score_minutes", "scoring", "tab:green"))


def stage_times(out: Path) -> list[dict]:
    manifest = json.loads((out / "grid.json").read_text())
    seen, rows = set(), []
    for chains in manifest["chains"].values():
        for chain in chains.values():
            for entry in chain:
                if entry["dir"] in seen:
                    continue
                seen.add(entry["dir"])
                path = out / entry["dir"] / "result.json"
                if not path.is_file():
                    continue
                result = json.loads(path.read_text())
                s = result["summary"]
                rows.append({"stage": entry["name"], "env_steps": s["steps"],
                             "train_minutes": s["minutes"], "eval_minutes": s["eval_minutes"],
                             "score_minutes": result["score_minutes"],
                             "total_minutes": result["total_minutes"],
                             "stopped": result.get("stopped", "budget")})
    return rows


def summarise(rows: list[dict]) -> dict:
    """The job's minutes from :func:`stage_times`'s rows: in all, by stage, training, and
    evaluation and scoring, and that in its two parts: the stages' training evaluations, and
    the scoring of their policies."""
    total = sum(r["total_minutes"] for r in rows)
    evaluations = sum(r["eval_minutes"] for r in rows)
    scoring = sum(r["score_minutes"] for r in rows)
    return {
        "minutes": round(total, 2),
        "stages": {r["stage"]: round(r["total_minutes"], 2) for r in rows},
        "train_minutes": round(sum(r["train_minutes"] for r in rows), 2),
        "eval_and_scoring_minutes": round(evaluations + scoring, 2),
        "eval_and_scoring_share": round((evaluations + scoring) / total, 3) if total else None,
        "training_eval_minutes": round(evaluations, 2),
        "scoring_minutes": round(scoring, 2),
        "stopped": {r["stage"]: r["stopped"] for r in rows},
    }


def plot_minutes(rows: list[dict], path: Path, label: str = "") -> Path:
    """Draw :func:`stage_times`'s rows as stacked horizontal bars (the first stage on top) into
    the PNG ``path``, written atomically, titled with ``label`` over a line of the totals;
    returns ``path``."""
    from plaid.viz.plots import plt, save_png  # matplotlib on its Agg backend

    summary = summarise(rows)
    fig, ax = plt.subplots(figsize=(8.0, 0.45 * len(rows) + 1.6))
    y = list(range(len(rows)))[::-1]
    left = [0.0] * len(rows)
    for key, name, colour in PARTS:
        width = [r[key] for r in rows]
        ax.barh(y, width, left=left, color=colour, label=name)
        left = [a + b for a, b in zip(left, width)]
    for yi, row, end in zip(y, rows, left):
        ax.text(end + 0.05, yi, f"{row['total_minutes']:.2f} min, {row['stopped']}",
                va="center", fontsize=8)
    ax.set_yticks(y, [r["stage"] for r in rows])
    ax.set_xlim(0, max(left, default=1.0) * 1.35)
    ax.set_xlabel("minutes")
    share = summary["eval_and_scoring_share"]
    totals = (f"{summary['minutes']:.2f} minutes of stages, evaluation and scoring "
              f"{summary['eval_and_scoring_minutes']:.2f}"
              + (f" ({100 * share:.1f} %)" if share is not None else ""))
    ax.set_title(f"{label}\n{totals}" if label else totals, fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    return save_png(fig, path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/plaid"))
    parser.add_argument("--throughput", action="store_true",
                        help="also measure the training / physics-floor ratio")
    parser.add_argument("--plot", type=Path, default=None, metavar="PATH",
                        help="also draw the stages' minutes into this PNG")
    parser.add_argument("--label", default="", help="the figure's title, before its totals")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if not (args.out / "grid.json").is_file():
        parser.error(f"--out {args.out} is not an experiment directory (no grid.json)")
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        parser.error(f"--plot must name a .png file, got {str(args.plot)!r}")
    rows = stage_times(args.out)
    result = {"out": str(args.out), **summarise(rows)}
    if args.plot is not None:
        result["plot"] = str(plot_minutes(rows, args.plot, args.label))
    if args.throughput:
        script = Path(__file__).with_name("train_throughput.py")
        line = subprocess.run([sys.executable, str(script), "--json"], check=True,
                              capture_output=True, text=True).stdout.strip().splitlines()[-1]
        result["train_over_physics_floor"] = round(json.loads(line)["ratio"], 3)
    emit(result, args.json)


if __name__ == "__main__":
    main()
