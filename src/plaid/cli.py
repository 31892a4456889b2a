"""The ``plaid`` command line.

* ``plaid render``: the reference walk on a terrain, as a GIF or MP4 and a gait strip; with
  ``--gallery``, also the terrain gallery.
* ``plaid run``: the demonstration that ``make run`` runs: the terrain gallery and the reference
  walk on flat and mixed terrain; its last line is a JSON summary of what it wrote.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Sequence

from plaid.physics.terrain import TERRAINS

FORMATS = ("gif", "mp4")


def _positive(kind: type):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if value <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value

    parse.__name__ = kind.__name__
    return parse


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="plaid",
        description="PLAiD: progressive learning and integration of locomotion skills via "
                    "distillation, on a planar MuJoCo biped.",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    render = commands.add_parser(
        "render", help="render the reference walk on a terrain (GIF/MP4 and a gait strip)",
        description="Render the reference walk on a terrain of kind --task: an animation "
                    "(reference_<task>.<format>) and a gait strip (reference_<task>_strip.png).",
    )
    render.add_argument("source", nargs="?", default=None, metavar="RUN_OR_CHECKPOINT",
                        help="a training run or checkpoint to render (arrives with training)")
    render.add_argument("--task", choices=list(TERRAINS), default="flat",
                        help="terrain to walk on (default: %(default)s)")
    render.add_argument("--seconds", type=_positive(float), default=4.0,
                        help="length of the animation in seconds (default: %(default)s)")
    render.add_argument("--format", dest="fmt", choices=FORMATS, default="gif",
                        help="animation format (default: %(default)s)")
    render.add_argument("--out", type=Path, default=Path("out/render"),
                        help="output folder (default: %(default)s)")
    render.add_argument("--seed", type=int, default=0,
                        help="seed of the terrain (default: %(default)s)")
    render.add_argument("--width", type=_positive(int), default=480,
                        help="animation width in pixels; the height is 9/16 of it "
                             "(default: %(default)s)")
    render.add_argument("--gallery", action="store_true",
                        help="also write the terrain gallery (terrains.png)")
    render.set_defaults(handler=_render)

    run = commands.add_parser(
        "run", help="the demonstration `make run` runs: terrain gallery and reference walks",
        description="Write the terrain gallery and the reference walk on flat and mixed "
                    "terrain; the last line printed is a JSON summary of the outputs.",
    )
    run.add_argument("--out", type=Path, default=Path("out/demo"),
                     help="output folder (default: %(default)s)")
    run.add_argument("--seed", type=int, default=0,
                     help="seed of the terrains (default: %(default)s)")
    run.set_defaults(handler=_run)
    return parser


def _render(args: argparse.Namespace) -> int:
    if args.source is not None:
        print(f"plaid render: error: rendering a trained policy ({args.source}) arrives with "
              f"training; for now `plaid render` renders the reference walk (leave out "
              f"RUN_OR_CHECKPOINT)", file=sys.stderr)
        return 2
    from plaid.viz.render import render_reference, terrain_gallery

    start = time.perf_counter()
    written = render_reference(args.task, args.out, seconds=args.seconds, fmt=args.fmt,
                               seed=args.seed, width=args.width)
    if args.gallery:
        written["gallery"] = terrain_gallery(args.out / "terrains.png", seed=args.seed)
    for name, path in written.items():
        print(f"{name:>9}: {path}")
    print(f"rendered in {time.perf_counter() - start:.1f} s")
    return 0


def _run(args: argparse.Namespace) -> int:
    from plaid.viz.render import render_reference, terrain_gallery

    start = time.perf_counter()
    out: Path = args.out
    outputs: dict[str, str] = {}
    steps = [
        ("terrain gallery", lambda: {"gallery": terrain_gallery(out / "terrains.png",
                                                                seed=args.seed)}),
        ("reference walk on flat", lambda: render_reference("flat", out, seed=args.seed)),
        ("reference walk on mixed", lambda: render_reference("mixed", out, seed=args.seed)),
    ]
    for i, (label, step) in enumerate(steps, 1):
        t = time.perf_counter()
        print(f"[{i}/{len(steps)}] {label} ...", flush=True)
        written = step()
        key = label.split(" on ")[-1] if " on " in label else None
        for name, path in written.items():
            outputs[f"{name}_{key}" if key else name] = str(path)
        print(f"[{i}/{len(steps)}] {label}: done in {time.perf_counter() - t:.1f} s", flush=True)
    print("wrote:")
    for name, path in outputs.items():
        print(f"  {name}: {path}")
    minutes = (time.perf_counter() - start) / 60.0
    print(json.dumps({"outputs": outputs, "minutes": round(minutes, 3)}), flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.handler(args))


if __name__ == "__main__":
    sys.exit(main())
