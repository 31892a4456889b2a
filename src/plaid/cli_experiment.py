"""The experiment commands of the ``plaid`` CLI: ``experiment``, ``report``, ``add-skill`` and
``run`` (the main job)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from plaid.cli_common import add_no_progress, out_dir, seed_number
from plaid.cli_common import fail as _fail
from plaid.config import ConfigError

FINAL_MIXED = "final_mixed"
"""File stem of the final policy's animation and strip on mixed terrain (the paper's Figure 7)."""


def add_commands(commands) -> None:
    experiment = commands.add_parser(
        "experiment", help="run a grid of curricula (PLAiD and its baselines) x seeds",
        description="Run every (method, seed) chain of stages of CONFIG (a preset name or a "
                    "YAML file of ExperimentConfig fields) into --out. Every stage is a "
                    "resumable unit: run the same command again after a stop and it continues "
                    "where it stopped; finished stages are never recomputed.",
    )
    experiment.add_argument("config", metavar="CONFIG", help="preset name or YAML file")
    experiment.add_argument("--methods", default=None,
                            help="comma-separated methods (default: the config's); of "
                                 "plaid, multitasker, parallel, tl-only, tl-only-distill")
    experiment.add_argument("--seeds", default=None,
                            help="seeds, e.g. 0-4 or 0,2 (default: the config's)")
    experiment.add_argument("--out", type=out_dir, required=True, help="experiment directory")
    experiment.add_argument("--workers", type=int, default=None,
                            help="stages run at once, sharing the cores (default: the "
                                 "config's); with --backend ray, at most this many at once "
                                 "(default: as many as the cluster's CPUs allow)")
    experiment.add_argument("--backend", choices=["local", "ray"], default="local",
                            help="where stages run: this machine's processes, or Ray tasks "
                                 "(default: %(default)s)")
    experiment.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                            help="--backend ray: the cluster to join (default: a local Ray "
                                 "instance sized to this machine)")
    experiment.add_argument("--no-report", action="store_true",
                            help="do not write the report at the end")
    experiment.add_argument("--plan", action="store_true",
                            help="train nothing and write nothing: print one JSON line per "
                                 "(method, seed, stage) with its key, state (done, resume or "
                                 "run), steps and the stages it depends on")
    experiment.add_argument("--reuse", type=Path, default=None, metavar="EXPERIMENT_DIR",
                            help="take the stages this grid shares with another experiment "
                                 "(same name and key, finished there) from it instead of "
                                 "training them: linked into --out, the other left as it was")
    _add_merge_flags(experiment)
    add_no_progress(experiment)
    experiment.set_defaults(handler=_experiment)

    report = commands.add_parser(
        "report", help="tables, task x stage matrix and figures of an experiment",
        description="Write report.md and a self-contained report.html (the paper's Tables 1 "
                    "and 2 beside ours, the task x stage matrix, learning curves) for an "
                    "experiment directory; a partial grid gives a partial report.",
    )
    report.add_argument("out", type=Path, metavar="EXPERIMENT_DIR")
    report.add_argument("--dest", type=Path, default=None,
                        help="report folder (default: EXPERIMENT_DIR/report)")
    report.add_argument("--force", action="store_true",
                        help="write over files in --dest that plaid did not write")
    report.set_defaults(handler=_report)

    publish = commands.add_parser(
        "publish", help="an experiment's results as data, without checkpoints",
        description="Copy what a report is made of (grid.json, experiment.yaml, and per stage "
                    "result.json, config.yaml and logs; no checkpoint) from EXPERIMENT_DIR "
                    "into --dest, with summary.json: per finished (method, seed) chain, the "
                    "final policy's success, distance and falls per task, each expert's "
                    "success, env steps, minutes, CPU, update dtype, commit and whether it "
                    "resumed. `plaid report DEST` then rebuilds the report from it.",
    )
    publish.add_argument("out", type=Path, metavar="EXPERIMENT_DIR")
    publish.add_argument("--dest", type=out_dir, required=True,
                         help="a new folder, or one that publish wrote before")
    publish.add_argument("--methods", default=None,
                         help="comma-separated methods (default: every method of the grid)")
    publish.set_defaults(handler=_publish)

    add_skill = commands.add_parser(
        "add-skill", help="add one more skill to a finished PLAiD run",
        description="Transfer-learn TASK from the final PLAiD policy of EXPERIMENT_DIR (with "
                    "--config and --set), then distil the old skills and the new one into one "
                    "policy with the experiment's last distillation's settings; prints, per "
                    "seed, the final policy's success, distance and falls on every task after "
                    "and before, and the new skill's expert.",
    )
    add_skill.add_argument("out", type=Path, metavar="EXPERIMENT_DIR")
    add_skill.add_argument("--task", required=True, help="the new skill's terrain (registered "
                                                         "terrains included)")
    add_skill.add_argument("--seeds", default=None,
                           help="which PLAiD seeds to extend (default: all in the experiment)")
    add_skill.add_argument("--config", type=Path, default=None, metavar="FILE",
                           help="YAML of training-config fields for the new skill's transfer "
                                "stage (its budget, shaping, terrain levels ...)")
    add_skill.add_argument("--set", dest="overrides", action="append", default=[],
                           metavar="KEY=VALUE",
                           help="a field of the new skill's transfer stage, over --config, "
                                "e.g. --set total_steps=2000000 --set "
                                "env.training.curriculum.enabled=true (repeatable)")
    add_no_progress(add_skill)
    add_skill.set_defaults(handler=_add_skill)

    run = commands.add_parser(
        "run", help="the main job (`make run`): the full PLAiD curriculum, then the report",
        description="Learn flat, incline, steps, slopes and gaps one after the other with "
                    "PLAiD (preset 'plaid', about 30 minutes on 2 cores; preset 'quick' takes a "
                    "few minutes), score the stages the preset's evaluation.intermediate names "
                    "and the final policy on every task and on mixed terrain, render the final "
                    "policy on mixed terrain and write the report. Stopped, "
                    "the same command resumes. The last line is a JSON summary.",
    )
    run.add_argument("--preset", default="plaid",
                     help="preset name or YAML file (default: %(default)s)")
    run.add_argument("--out", type=out_dir, default=None,
                     help="experiment directory (default: out/<preset>)")
    run.add_argument("--seed", type=seed_number, default=0, help="seed (default: %(default)s)")
    _add_merge_flags(run)
    add_no_progress(run)
    run.set_defaults(handler=_run)


def _add_merge_flags(parser) -> None:
    """--extend / --replace: what to do with an --out that holds an experiment with another
    config (without either, the command refuses and says what differs)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--extend", dest="merge", action="store_const", const="extend",
                       default="new", help="--out holds another config: keep its chains and "
                                           "add this config's beside them")
    group.add_argument("--replace", dest="merge", action="store_const", const="replace",
                       help="--out holds another config: make this config the experiment's "
                            "(stages no chain uses any more are listed, never deleted; "
                            "scores made with another episode length, seed, success "
                            "fraction or checkpoint are made again, on more episodes than "
                            "asked kept)")


def _check_directory(grid, mode: str) -> None:
    """Refuse a directory holding another config unless ``mode`` says what to do; list the
    stages that a replace leaves unused."""
    from plaid.experiment.directory import check_directory

    orphans = check_directory(grid, mode)
    if orphans:
        print(f"--replace: {len(orphans)} stage(s) in {grid.out / 'stages'} are no longer in "
              f"any chain (kept on disk): {', '.join(orphans)}", file=sys.stderr, flush=True)


def _outcome_rc(outcome) -> int:
    for label, error in outcome.failed.items():
        print(f"stage {label} failed:\n{error}", file=sys.stderr)
    if outcome.skipped:
        print(f"skipped (a stage they need failed): {', '.join(outcome.skipped)}",
              file=sys.stderr)
    return 0 if outcome.ok else 1


def _experiment(args: argparse.Namespace) -> int:
    from plaid.experiment.backends import local_backend
    from plaid.experiment.config import load_experiment, parse_seeds
    from plaid.experiment.grid import build_grid
    from plaid.experiment.reuse import reusable, reuse_stages
    from plaid.experiment.scheduler import run_grid

    try:
        config = load_experiment(args.config)
        methods = args.methods.split(",") if args.methods else None
        seeds = parse_seeds(args.seeds) if args.seeds is not None else None
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
        grid = build_grid(config, args.out, methods, seeds)
        _check_directory(grid, args.merge)
        if args.address and args.backend != "ray":
            raise ValueError("--address needs --backend ray")
        reused = reusable(grid, args.reuse) if args.reuse is not None else []
        if args.plan:
            from plaid.experiment.preview import plan_lines

            for line in plan_lines(grid, frozenset(p.name for p in reused)):
                print(json.dumps(line), flush=True)
            return 0

        if args.backend == "ray":
            from plaid.experiment.ray_backend import RayBackend

            backend = RayBackend(config.evaluation, args.address,
                                 config.cluster.cpus_per_stage, config.cluster.retries,
                                 workers=args.workers)
        else:
            backend = local_backend(grid, args.workers, progress=not args.no_progress)
        try:
            backend.check(grid.jobs)
        except ConfigError:
            backend.close()
            raise
        if reused:  # after every check: nothing is linked in for a run that is refused
            taken = reuse_stages(grid, args.reuse)
            print(f"took {len(taken)} finished stage(s) from {args.reuse}: {', '.join(taken)}",
                  flush=True)
    except (ConfigError, ValueError, OSError, RuntimeError) as err:
        return _fail("experiment", str(err))
    outcome = run_grid(grid, args.workers, progress=not args.no_progress, backend=backend,
                       mode="replace" if args.merge == "replace" else "extend")
    rc = _outcome_rc(outcome)
    summary = {"out": str(args.out), "stages_run": len(outcome.ran),
               "stages_rescored": len(outcome.rescored),
               "stages_already_done": len(outcome.done), "failed": sorted(outcome.failed),
               "skipped": outcome.skipped, "minutes": round(outcome.minutes, 2)}
    if not args.no_report:
        summary["report"] = str(_write_report(args.out))
    print(json.dumps(summary), flush=True)
    return rc


def _write_report(out: Path) -> Path:
    from plaid.experiment.report import write_report

    return write_report(out)


def _report(args: argparse.Namespace) -> int:
    from plaid.experiment.report import write_report

    dest = args.dest or args.out / "report"
    extra = {}  # the final policy's animation, rendered by `plaid run` into OUT/report
    if dest.resolve() != (args.out / "report").resolve():
        extra = {p.name: p for p in (args.out / "report").glob(f"{FINAL_MIXED}*")}
    try:
        path = write_report(args.out, dest, extra_images=extra or None, force=args.force)
    except (ValueError, OSError) as err:
        return _fail("report", str(err))
    print(path)
    return 0


def _publish(args: argparse.Namespace) -> int:
    from plaid.experiment.publish import publish

    methods = args.methods.split(",") if args.methods else None
    try:
        path = publish(args.out, args.dest, methods)
    except (ValueError, OSError) as err:
        return _fail("publish", str(err))
    print(path)
    return 0


def _render_final(out: Path, seed: int) -> None:
    """The final PLAiD policy crossing mixed terrain (the paper's Figure 7)."""
    from plaid.experiment.manifest import final_stage
    from plaid.viz.policy import render_policy

    render_policy(final_stage(out, "plaid", seed), "mixed", out / "report", seconds=12.0,
                  seed=seed, width=560, stem=FINAL_MIXED, force=True)  # the run's own report


def _run(args: argparse.Namespace) -> int:
    from plaid.experiment.config import load_experiment
    from plaid.experiment.grid import build_grid
    from plaid.experiment.report import load_grid, summary
    from plaid.compat import stage_minutes
    from plaid.experiment.scheduler import run_grid
    from plaid.experiment.stage import read_result

    start = time.perf_counter()
    name = Path(args.preset).stem
    out = args.out or Path("out") / name
    try:
        config = load_experiment(args.preset)
        grid = build_grid(config, out, ["plaid"], [args.seed])
        _check_directory(grid, args.merge)
    except (ConfigError, ValueError, OSError) as err:
        return _fail("run", str(err))
    stages = len(grid.jobs)
    print(f"plaid run: PLAiD over {', '.join(config.tasks)} ({stages} stages, preset {name}, "
          f"seed {args.seed}) into {out}", flush=True)
    outcome = run_grid(grid, 1, progress=not args.no_progress,
                       mode="replace" if args.merge == "replace" else "extend")
    rc = _outcome_rc(outcome)
    if rc:
        return rc
    print("rendering the final policy on mixed terrain ...", flush=True)
    _render_final(out, args.seed)  # into out/report, where the report finds it
    report = _write_report(out)
    result = summary(load_grid(out), "plaid", args.seed)
    stages_took = sum(stage_minutes(read_result(j.dir)) for j in grid.jobs)
    line = {"minutes": round((time.perf_counter() - start) / 60.0, 2),
            "stage_minutes": round(stages_took, 2), **result, "report": str(report)}
    print(f"report: {report}")
    print(json.dumps(line), flush=True)
    return 0


def _add_skill(args: argparse.Namespace) -> int:
    """TL + distillation of one more task; a stopped add-skill resumes when run again."""
    from plaid.experiment.add_skill import new_stage_settings, plan_addition
    from plaid.experiment.scheduler import run_grid

    try:
        settings = new_stage_settings(args.config, args.overrides)
        addition = plan_addition(args.out, args.task, args.seeds, settings)
    except (ConfigError, ValueError, OSError) as err:
        return _fail("add-skill", str(err))
    note = addition.start()
    if note:
        print(note, file=sys.stderr, flush=True)
    outcome = run_grid(addition.grid, 1, progress=not args.no_progress)
    rc = _outcome_rc(outcome)
    if rc:
        return rc
    print(json.dumps(addition.summary(_write_report(args.out))), flush=True)
    return 0
