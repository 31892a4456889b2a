"""The ``plaid`` command line.

* ``plaid train``: learn a task with PPO or the paper's positive-TD learner, from scratch or
  from a trained policy (transfer learning); ``--resume`` continues a stopped run.
* ``plaid eval``: the paper's score of a trained policy on a task, as one JSON line.
* ``plaid render``: the reference walk on a terrain, or a trained policy
  (``plaid render RUN_OR_CHECKPOINT``), as a GIF or MP4 and a gait strip; with ``--gallery``,
  also the terrain gallery.
* ``plaid plot``: learning curves of runs, as a PNG.
* ``plaid experiment``: a grid of curricula (PLAiD and its baselines) x seeds, every stage a
  resumable unit; run the same command again to continue after a stop.
* ``plaid report``: the paper's tables, the task x stage matrix and the figures of an experiment,
  as Markdown and a self-contained HTML page.
* ``plaid add-skill``: one more skill for a finished PLAiD run (transfer learning, then a
  distillation of old and new), with what the old skills lost.
* ``plaid run``: the main job that ``make run`` runs: the full PLAiD curriculum over the five
  terrains (preset ``plaid``), the zero-shot mixed-terrain test and the report; its last line is
  a JSON summary.
* ``plaid demo``: the terrain gallery, the reference walk on flat and mixed terrain, and PPO
  learning to walk on flat, scored and rendered.
* ``plaid list terrains|presets|methods``: the names the other commands accept.

A bad input is one line on stderr, ``plaid <command>: error: ...``, and exit code 2, before any
work starts (:mod:`plaid.cli_common`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from plaid.cli_common import Parser, add_no_progress, fail, finite_positive, out_dir, seed_number
from plaid.limits import (MAX_EPISODE_SECONDS, MAX_EPISODES, MAX_MINUTES, MAX_RENDER_WIDTH,
                          MAX_TOTAL_STEPS)
from plaid.cli_files import demo_command, export_command, plot_command, render_command
from plaid.cli_train import train as train_command
from plaid.physics.terrain import terrain_names

FORMATS = ("gif", "mp4")
LISTS = ("terrains", "presets", "methods")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("plaid")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="plaid",
        description="PLAiD: progressive learning and integration of locomotion skills via "
                    "distillation, on a planar MuJoCo biped.",
    )
    parser.add_argument("--version", action="version", version=f"plaid {_version()}",
                        help="print plaid's version and exit")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    terrains = list(terrain_names())

    render = commands.add_parser(
        "render", help="render the reference walk on a terrain (GIF/MP4 and a gait strip)",
        description="Render the reference walk on the terrain --task: an animation "
                    "(reference_<task>.<format>) and a gait strip (reference_<task>_strip.png).",
    )
    render.add_argument("source", nargs="?", default=None, metavar="RUN_OR_CHECKPOINT",
                        help="a training run or checkpoint: render its policy instead of the "
                             "reference walk")
    render.add_argument("--task", choices=terrains, default=None,
                        help="terrain to walk on (default: the run's task for a policy, flat "
                             "for the reference walk)")
    render.add_argument("--seconds", type=finite_positive(float, MAX_EPISODE_SECONDS),
                        default=4.0,
                        help="length of the animation in seconds (default: %(default)s)")
    render.add_argument("--format", dest="fmt", choices=FORMATS, default="gif",
                        help="animation format (default: %(default)s)")
    render.add_argument("--out", type=out_dir, default=Path("out/render"),
                        help="output folder (default: %(default)s)")
    render.add_argument("--seed", type=seed_number, default=0,
                        help="seed of the terrain (default: %(default)s)")
    render.add_argument("--width", type=finite_positive(int, MAX_RENDER_WIDTH), default=480,
                        help="animation width in pixels; the height is 9/16 of it "
                             "(default: %(default)s)")
    render.add_argument("--gallery", action="store_true",
                        help="also write the terrain gallery (terrains.png)")
    render.add_argument("--force", action="store_true",
                        help="write over files in --out that plaid did not write")
    render.set_defaults(handler=render_command)

    train = commands.add_parser(
        "train", help="learn a task (PPO or the paper's positive-TD learner)",
        description="Train a policy on one task. Settings come from the defaults, then "
                    "--config, then the flags, then --set overrides; the run directory gets "
                    "config.yaml, progress.csv, eval.csv, tb/ and checkpoints/.",
    )
    train.add_argument("--task", choices=terrains, default=None,
                       help="terrain to learn (default: flat)")
    train.add_argument("--algo", choices=["ppo", "ptd", "cacla", "distill"], default=None,
                       help="learner (default: ppo)")
    train.add_argument("--seed", type=seed_number, default=None, help="random seed (default: 0)")
    train.add_argument("--out", type=out_dir, required=True,
                       help="run directory; one that already holds a run needs --resume or "
                            "--force")
    train.add_argument("--steps", type=finite_positive(int, MAX_TOTAL_STEPS), default=None,
                       help="budget in env steps (default: the config's total_steps)")
    train.add_argument("--minutes", type=finite_positive(float, MAX_MINUTES), default=None,
                       help="budget in minutes of training")
    train.add_argument("--init", default=None, metavar="RUN_OR_CHECKPOINT",
                       help="start from this policy (transfer learning); a blind policy is "
                            "made sighted by input injection when net.kind=sighted")
    train.add_argument("--config", type=Path, default=None,
                       help="YAML file of TrainConfig fields (with --resume: only if it is the "
                            "run's own config)")
    train.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="FIELD=VALUE", help="override a config field, e.g. "
                       "--set ppo.lr=1e-4 --set net.kind=sighted (repeatable)")
    train.add_argument("--resume", action="store_true",
                       help="continue the run in --out from its last checkpoint, with its own "
                            "config (torch_threads and physics_threads may change)")
    train.add_argument("--force", action="store_true",
                       help="start afresh even if --out holds a run: the old run is moved "
                            "aside to OUT.old-<time>, never deleted")
    add_no_progress(train)
    train.set_defaults(handler=train_command)

    evaluate = commands.add_parser(
        "eval", help="does a trained policy cross a terrain? success, falls, distance, score",
        description="Run the policy's mean action on --episodes terrains for --seconds each "
                    "and report success (the fraction of episodes that covered 80 % of the "
                    "target speed's distance without falling) and the fall rate, each with "
                    "its 95 % interval, the mean distance and speed, and the paper's score "
                    "(mean reward per step, a fall scoring 0 for the rest).",
    )
    evaluate.add_argument("source", metavar="RUN_OR_CHECKPOINT",
                          help="a training run directory or a checkpoint file")
    evaluate.add_argument("--task", choices=terrains, default=None,
                          help="terrain (default: the task it was trained on)")
    evaluate.add_argument("--episodes", type=finite_positive(int, MAX_EPISODES), default=10,
                          help="episodes, each on its own terrain (default: %(default)s)")
    evaluate.add_argument("--seconds", type=finite_positive(float, MAX_EPISODE_SECONDS),
                          default=100.0,
                          help="length of each episode in seconds; the paper's is 100 "
                               "(default: %(default)s)")
    evaluate.add_argument("--seed", type=seed_number, default=1000,
                          help="seed of the terrains and starts (default: %(default)s)")
    evaluate.add_argument("--which", choices=["best", "latest"], default="best",
                          help="checkpoint of a run directory (default: %(default)s)")
    evaluate.add_argument("--terrain", metavar="FIELD=VALUE", action="append", default=[],
                          help="override a field of the task's terrain config, e.g. --terrain "
                               "ramp_length=[6,10] on incline (repeatable; default: the "
                               "paper's ranges)")
    evaluate.add_argument("--json", action="store_true", help="print only the JSON line")
    evaluate.set_defaults(handler=_eval)

    plot = commands.add_parser(
        "plot", help="learning curves of one or more runs (PNG)",
        description="Evaluation score and training reward against training minutes or env "
                    "steps, one line per run.",
    )
    plot.add_argument("runs", nargs="+", metavar="RUN", help="training run directories")
    plot.add_argument("--out", type=Path, required=True,
                      help="PNG file to write: a new one, or one that plaid wrote")
    plot.add_argument("--force", action="store_true",
                      help="write over an existing file that plaid did not write (never over "
                           "a run's own files)")
    plot.add_argument("--labels", nargs="+", default=None,
                      help="legend label of each run, in order (default: the directory names)")
    plot.add_argument("--x", choices=["minutes", "steps"], default="minutes",
                      help="horizontal axis: training minutes or env steps "
                           "(default: %(default)s)")
    plot.add_argument("--title", default=None, help="figure title (default: none)")
    plot.set_defaults(handler=plot_command)

    export = commands.add_parser(
        "export", help="a trained policy as an ONNX or TorchScript file that runs without plaid",
        description="Write the policy's mean action, with its observation normaliser, as a "
                    "file of one input 'obs' (n, 104) float32 and one output 'action' (n, "
                    "11); its metadata names the action mode, control rate and tasks. ONNX "
                    "runs in onnxruntime, TorchScript in torch.jit.load.",
    )
    export.add_argument("source", metavar="RUN_OR_CHECKPOINT",
                        help="a training run directory or a checkpoint file")
    export.add_argument("--format", choices=["onnx", "torchscript"], default="onnx",
                        help="file format (default: %(default)s)")
    export.add_argument("--out", type=Path, required=True, help="the file to write")
    export.add_argument("--which", choices=["best", "latest"], default="best",
                        help="checkpoint of a run directory (default: %(default)s)")
    export.add_argument("--force", action="store_true", help="replace an existing --out")
    export.set_defaults(handler=export_command)

    from plaid.cli_experiment import add_commands

    add_commands(commands)

    run = commands.add_parser(
        "demo", help="a first look: terrains, reference walks, a learned walk on flat",
        description="Write the terrain gallery and the reference walk on flat and mixed "
                    "terrain, then train PPO on flat for --train-steps, score it over 100 s "
                    "episodes and render it; the last line printed is a JSON summary.",
    )
    run.add_argument("--out", type=out_dir, default=Path("out/demo"),
                     help="output folder (default: %(default)s)")
    run.add_argument("--seed", type=seed_number, default=0,
                     help="seed of the terrains and of the training (default: %(default)s)")
    run.add_argument("--train-steps", type=finite_positive(int, MAX_TOTAL_STEPS, zero=True),
                     default=307_200,
                     help="train PPO on flat for this many env steps (about 2 minutes on 2 "
                          "cores), then score and render the learned walk (0 to skip; "
                          "default: %(default)s)")
    run.add_argument("--force", action="store_true",
                     help="write over files in --out that plaid did not write")
    run.set_defaults(handler=demo_command)

    listing = commands.add_parser(
        "list", help="list the terrains, experiment presets or methods, one name a line",
        description="Print the names that --task (terrains), `plaid experiment` and `plaid run "
                    "--preset` (presets) and --methods (methods) accept, one a line.",
    )
    listing.add_argument("what", choices=LISTS, help="what to list: %(choices)s")
    listing.set_defaults(handler=_list)
    return parser


def _list(args: argparse.Namespace) -> int:
    if args.what == "terrains":
        names = terrain_names()
    else:
        from plaid.experiment.config import METHODS, presets

        names = presets() if args.what == "presets" else METHODS
    for name in names:
        print(name)
    return 0


def eval_env_config(env_config, task: str, terrain: Sequence[str] = ()):
    """The env config ``plaid eval`` measures ``task`` in: the run's, with ``terrain``'s
    ``field=value`` items (YAML values) as the task's terrain overrides, if any."""
    import dataclasses

    from plaid.config import ConfigError, parse_yaml

    if not terrain:
        return env_config
    params = {}
    for item in terrain:
        field, eq, raw = item.partition("=")
        if not eq:
            raise ConfigError(f"--terrain {item!r} must look like field=value")
        params[field.strip()] = parse_yaml(raw, f"--terrain {item}")
    return dataclasses.replace(env_config, terrain=task, terrain_params=params)


def _eval(args: argparse.Namespace) -> int:
    from plaid.train.checkpoint import CheckpointError
    from plaid.train.evaluate import Evaluator
    from plaid.train.runner import load_policy

    try:
        act, config = load_policy(args.source, args.which)
    except CheckpointError as err:
        return fail("eval", str(err))
    task = args.task or config.task
    try:
        env_config = eval_env_config(config.env_config, task, args.terrain)
        evaluator = Evaluator(env_config, task, args.episodes, args.seconds, args.seed)
    except ValueError as err:  # ConfigError included
        return fail("eval", str(err))
    result = evaluator(act)
    result["source"] = str(args.source)
    if args.terrain:
        result["terrain_params"] = env_config.terrain_params
    if not args.json:
        (s0, s1), (f0, f1) = result["success_ci"], result["fall_rate_ci"]
        print(f"{task}, {result['episodes']} episodes: success {result['success']:.2f} "
              f"[95 % {s0:.2f}-{s1:.2f}], falls {result['fall_rate']:.2f} [{f0:.2f}-{f1:.2f}], "
              f"{result['distance']:.1f} m at {result['speed']:.2f} m/s; paper's score "
              f"{result['score']:.3f} +- {result['score_std']:.3f}", file=sys.stderr)
    print(json.dumps(result), flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except KeyboardInterrupt as err:  # SIGINT or SIGTERM: the trainer saved where it stopped
        print(f"plaid {args.command}: {_interrupted(args, err)}", file=sys.stderr, flush=True)
        return signal_exit_code(err)


def signal_exit_code(err: KeyboardInterrupt) -> int:
    """The shell's code for a command stopped by a signal, 128 + its number: 130 for SIGINT
    (Ctrl-C, or a KeyboardInterrupt that names none), 143 for SIGTERM."""
    import signal

    name = getattr(err, "signal_name", None)
    if name is None and err.args and isinstance(err.args[0], str):
        name = err.args[0]
    number = getattr(signal, str(name), None) if str(name).startswith("SIG") else None
    return 128 + int(number if isinstance(number, signal.Signals) else signal.SIGINT)


def _interrupted(args: argparse.Namespace, err: KeyboardInterrupt) -> str:
    """One line for a stopped command: what was saved, and the command that continues it."""
    from plaid.train.runner import Interrupted

    if args.command == "train":
        again = f"plaid train --out {args.out} --resume"
    else:  # the experiment commands resume when given the same command again
        again = "the same command again"
    if isinstance(err, Interrupted):
        saved = str(err)
    elif args.command == "train":
        saved = "interrupted"
    else:  # the grid's own handler names the signal; its stages stopped with checkpoints
        saved = (f"stopped by {err.args[0]}" if err.args else "interrupted") + \
            "; finished stages are kept, and a stopped one continues from its checkpoint"
    return f"{saved}; resume with {again}"


if __name__ == "__main__":
    sys.exit(main())
