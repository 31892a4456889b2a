"""The ``plaid`` commands that write files for people to look at: ``render``, ``plot``,
``export`` and ``demo``. Each writes a new file, or one that plaid wrote before and nobody
changed since, unless ``--force``; never a run's own files (:mod:`plaid.outputs`)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from plaid.cli_common import fail


def _render_policy(args: argparse.Namespace) -> int:
    from plaid.train.checkpoint import CheckpointError
    from plaid.viz.policy import render_policy

    start = time.perf_counter()
    try:
        rendered = render_policy(args.source, args.task, args.out, args.seconds, args.fmt,
                                 args.seed, args.width, force=args.force)
    except (CheckpointError, ValueError) as err:  # OutputError and the size bounds included
        return fail("render", str(err))
    for name, path in rendered["written"].items():
        print(f"{name:>9}: {path}")
    print(f"{rendered['task']}: score {rendered['score']:.3f}, fell: {rendered['fell']}, "
          f"rendered in {time.perf_counter() - start:.1f} s")
    return 0


def render_command(args: argparse.Namespace) -> int:
    if args.source is not None:
        return _render_policy(args)
    from plaid.outputs import check_outputs
    from plaid.viz.files import render_reference, terrain_gallery

    start = time.perf_counter()
    try:
        if args.gallery:
            check_outputs([args.out / "terrains.png"], args.force)
        written = render_reference(args.task or "flat", args.out, seconds=args.seconds,
                                   fmt=args.fmt, seed=args.seed, width=args.width,
                                   force=args.force)
    except ValueError as err:  # OutputError and the size bounds included
        return fail("render", str(err))
    if args.gallery:
        written["gallery"] = terrain_gallery(args.out / "terrains.png", seed=args.seed)
    for name, path in written.items():
        print(f"{name:>9}: {path}")
    print(f"rendered in {time.perf_counter() - start:.1f} s")
    return 0


def export_command(args: argparse.Namespace) -> int:
    from plaid.export import export_policy
    from plaid.train.checkpoint import CheckpointError

    try:
        path = export_policy(args.source, args.out, args.format, args.which, args.force)
    except ModuleNotFoundError as err:
        return fail("export", f"{err.name} is not installed: pip install 'plaid[export]'")
    except (CheckpointError, ValueError, OSError) as err:
        return fail("export", str(err))
    print(path)
    return 0


def plot_command(args: argparse.Namespace) -> int:
    from plaid.outputs import check_outputs
    from plaid.viz.plots import learning_curves

    if args.out.suffix.lower() != ".png":
        return fail("plot", f"--out {args.out}: plot writes a PNG; name a file ending in .png")
    try:
        check_outputs([args.out], args.force)
    except ValueError as err:
        return fail("plot", str(err))
    missing = [r for r in args.runs if not (Path(r) / "eval.csv").is_file()
               and not (Path(r) / "progress.csv").is_file()]
    if missing:
        return fail("plot", f"not run directories (no eval.csv or progress.csv): "
                             f"{', '.join(missing)}")
    try:
        path = learning_curves(args.runs, args.out, args.labels, args.x, args.title)
    except ValueError as err:
        return fail("plot", str(err))
    print(path)
    return 0


def demo_command(args: argparse.Namespace) -> int:
    from plaid.experiment.demo import demo

    try:
        summary = demo(args.out, args.seed, args.train_steps, force=args.force)
    except ValueError as err:  # OutputError included: both before any work
        return fail("demo", str(err))
    print(json.dumps(summary), flush=True)
    return 0
