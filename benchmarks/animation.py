"""Writing a GIF of the side view: one palette for the clip against a palette per frame.

Renders the reference walk on a terrain of ``--task`` (``--seconds`` at 25 fps, the report's
animation size) and writes the frames as a GIF twice in the same process, ``--repeats`` times
in turn: with :func:`plaid.viz.files.save_animation` (one median-cut palette for the clip, a
5-bit lookup table) and with imageio's GIF writer (a palette per frame, how plaid wrote GIFs
before). Reports the render's and both writers' seconds (the fastest of the repeats), their
ratio, both files' sizes and each one's mean and largest error against the frames, per RGB
channel in levels of 255.

    python benchmarks/animation.py --json
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from plaid.motion.reference import GaitConfig, ReferenceGait
from plaid.physics import terrain as terrains
from plaid.physics.terrain import TerrainGrid
from plaid.viz.files import GIF_FPS, _pose_model, save_animation
from plaid.viz.render import SideView, reference_qpos, rest_height

from _report import emit


def per_frame_palettes(frames: list[np.ndarray], path: Path) -> None:
    """The writer before: imageio's GIF plugin, which quantises every frame on its own."""
    import imageio.v2 as imageio

    imageio.mimwrite(path, frames, format="GIF", duration=1000.0 / GIF_FPS, loop=0)


def read_back(path: Path) -> np.ndarray:
    import imageio.v2 as imageio

    return np.stack(imageio.mimread(path))[..., :3]


def measure(task: str = "mixed", seconds: float = 12.0, width: int = 560, repeats: int = 2,
            seed: int = 0) -> dict:
    model = _pose_model()
    profile = terrains.generate(task, np.random.default_rng(seed), TerrainGrid())
    qpos = reference_qpos(ReferenceGait(GaitConfig()), profile, seconds, GIF_FPS,
                          rest_height(model))
    start = time.perf_counter()
    frames = SideView(model, width=width, height=width * 9 // 16).frames(qpos, profile)
    render_s = time.perf_counter() - start
    writers = {"one_palette": lambda f, p: save_animation(f, p, fps=GIF_FPS),
               "palette_per_frame": per_frame_palettes}
    best = {name: float("inf") for name in writers}
    result: dict = {"task": task, "frames": len(frames), "size": [width, width * 9 // 16],
                    "render_s": round(render_s, 3)}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            for name, write in writers.items():
                path = Path(tmp) / f"{name}.gif"
                start = time.perf_counter()
                write(frames, path)
                best[name] = min(best[name], time.perf_counter() - start)
        truth = np.stack(frames).astype(np.int16)
        for name in writers:
            path = Path(tmp) / f"{name}.gif"
            error = np.abs(read_back(path).astype(np.int16) - truth)
            result[f"{name}_s"] = round(best[name], 3)
            result[f"{name}_bytes"] = path.stat().st_size
            result[f"{name}_mean_error"] = round(float(error.mean()), 4)
            result[f"{name}_max_error"] = int(error.max())
    result["speedup"] = round(best["palette_per_frame"] / best["one_palette"], 2)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="mixed")
    parser.add_argument("--seconds", type=float, default=12.0)
    parser.add_argument("--width", type=int, default=560)  # the report's animation
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--json", action="store_true", help="one JSON line")
    args = parser.parse_args()
    emit(measure(args.task, args.seconds, args.width, args.repeats), args.json)


if __name__ == "__main__":
    main()
