"""The side view's files: animations, gait strips, the terrain gallery and the reference walk.

* :func:`save_animation` writes frames (from :class:`plaid.viz.render.SideView`) as a GIF or an
  MP4; :func:`gait_strip` overlays poses along the terrain in one PNG; :func:`terrain_gallery`
  draws a panel per terrain; :func:`render_reference` plays the reference walk on a terrain and
  writes its animation and strip.
* Every file is written atomically (:mod:`plaid.io`), and each function returns its path.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from plaid.outputs import check_outputs, output_path
from plaid.limits import check_animation
from plaid.motion.reference import ReferenceGait
from plaid.physics import terrain as terrains
from plaid.physics.terrain import TerrainGrid, TerrainProfile
from plaid.viz.render import (EDGE_COLOR, GROUND_COLOR, SKY_COLOR, SURFACE_COLOR, Part, SideView,
                              body_parts, distance_ticks, lighten, outline, part_color,
                              reference_qpos, rest_height, set_pose, terrain_polygon)

GIF_FPS = 25
"""GIF frame delays are whole centiseconds: 25 fps (4 cs) plays at exactly the right speed."""
MP4_FPS = 30


def _even(frames: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Pad frames to even sizes (H.264 in yuv420p needs them)."""
    out = []
    for f in frames:
        h, w = f.shape[:2]
        if h % 2 or w % 2:
            f = np.pad(f, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        out.append(f)
    return out


GIF_PALETTE_FRAMES = 20
"""Frames, spread over the clip, whose colours choose a GIF's one palette."""


def gif_palette(frames: Sequence[np.ndarray], colors: int = 256) -> np.ndarray:
    """One palette for a whole clip, ``(k, 3)`` uint8 with ``k <= colors``: median cut over the
    colours of up to :data:`GIF_PALETTE_FRAMES` frames spread over it. The side view draws few
    colours (sky, ground, the parts and their antialiased edges), so one palette serves every
    frame, where a palette per frame costs most of a GIF's writing time."""
    from PIL import Image

    step = max(1, -(-len(frames) // GIF_PALETTE_FRAMES))
    mosaic = Image.fromarray(np.concatenate(list(frames[::step]), axis=0))
    chosen = mosaic.quantize(colors=colors, method=Image.Quantize.MEDIANCUT,
                             dither=Image.Dither.NONE)
    used = len(chosen.getcolors(colors) or ())  # entries past the used ones are padding
    return np.asarray(chosen.getpalette()[: 3 * max(used, 1)], dtype=np.uint8).reshape(-1, 3)


def palette_indices(frames: Sequence[np.ndarray], palette: np.ndarray) -> list[np.ndarray]:
    """Each frame as ``(H, W)`` uint8 indices of the nearest ``palette`` colour (squared RGB
    distance), looked up in a table of 5 bits per channel: a pixel maps to the colour nearest
    the centre of its 8 x 8 x 8 cell."""
    centres = (np.indices((32, 32, 32)).reshape(3, -1).T * 8 + 4).astype(np.float32)
    pal = palette.astype(np.float32)
    table = np.argmin((pal * pal).sum(1) - 2.0 * centres @ pal.T, axis=1).astype(np.uint8)
    out = []
    for f in frames:
        cell = (f >> 3).astype(np.intp)
        out.append(table[(cell[..., 0] << 10) | (cell[..., 1] << 5) | cell[..., 2]])
    return out


def _write_gif(path: Path, frames: Sequence[np.ndarray], fps: float) -> None:
    """A looping GIF of ``frames`` with one palette (:func:`gif_palette`) at ``path``."""
    from PIL import Image

    palette = gif_palette(frames)
    flat = palette.ravel().tolist()
    images = []
    for idx in palette_indices(frames, palette):
        image = Image.frombytes("P", (idx.shape[1], idx.shape[0]), idx.tobytes())
        image.putpalette(flat)
        images.append(image)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000.0 / fps), loop=0)


def save_animation(frames: Sequence[np.ndarray], path: str | os.PathLike,
                   fps: float | None = None) -> Path:
    """Write ``frames`` (``(H, W, 3)`` uint8) as a looping GIF (``.gif``) or an H.264 MP4
    (``.mp4``), atomically. ``fps`` defaults to 25 for GIFs and 30 for MP4s; a GIF has one
    palette for all its frames (:func:`gif_palette`)."""
    import imageio.v2 as imageio

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"unknown animation format {path.suffix!r}; use .gif or .mp4")
    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError("no frames to save")
    shapes = {f.shape for f in frames}
    if len(shapes) != 1 or frames[0].ndim != 3 or frames[0].shape[2] != 3:
        raise ValueError(f"frames must all be (H, W, 3) uint8 of one size, got {sorted(shapes)}")

    if suffix == ".gif":
        fps = GIF_FPS if fps is None else fps

        def write(tmp: Path) -> None:
            _write_gif(tmp, frames, fps)
    else:
        fps = MP4_FPS if fps is None else fps

        def write(tmp: Path) -> None:
            with imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                    pixelformat="yuv420p", macro_block_size=1,
                                    ffmpeg_log_level="error") as writer:
                for f in _even(frames):
                    writer.append_data(f)

    with output_path(path) as tmp:
        write(tmp)
    return path


def _save_figure(fig: Figure, path: str | os.PathLike) -> Path:
    FigureCanvasAgg(fig)
    with output_path(path) as tmp:
        fig.savefig(tmp, format="png", facecolor=fig.get_facecolor())
    return Path(path)


def _draw_terrain(ax, profile: TerrainProfile, x0: float, x1: float, bottom: float) -> None:
    ax.add_patch(Polygon(terrain_polygon(profile, x0, x1, bottom), closed=True,
                         facecolor=GROUND_COLOR, edgecolor=SURFACE_COLOR, linewidth=1.0,
                         joinstyle="round", zorder=1))
    ax.add_collection(LineCollection(distance_ticks(profile, x0, x1, 0.1),
                                     colors=[SURFACE_COLOR], linewidths=1.0, zorder=1.5))


def _draw_biped(ax, model: mujoco.MjModel, data: mujoco.MjData, parts: list[Part],
                fade: float = 0.0, zorder: float = 2.0, linewidth: float = 0.5) -> None:
    for i, part in enumerate(parts):
        shape = outline(model, data, part)
        style = dict(facecolor=lighten(part_color(part), fade),
                     edgecolor=lighten(EDGE_COLOR, fade), linewidth=linewidth,
                     zorder=zorder + i * 1e-3)
        if part.shape == "sphere":
            ax.add_patch(Circle(tuple(shape[0]), shape[1, 0], **style))
        else:
            ax.add_patch(Polygon(shape, closed=True, joinstyle="round", **style))


def _body_extent(model: mujoco.MjModel, data: mujoco.MjData, parts: list[Part]) -> np.ndarray:
    """``(x_min, x_max, z_min, z_max)`` of the posed biped."""
    pts = []
    for part in parts:
        shape = outline(model, data, part)
        if part.shape == "sphere":
            c, r = shape[0], shape[1, 0]
            shape = np.array([c - r, c + r])
        pts.append(shape)
    pts = np.concatenate(pts)
    return np.array([pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max()])


def gait_strip(qpos_seq: np.ndarray, profile: TerrainProfile, model: mujoco.MjModel,
               path: str | os.PathLike, n: int = 8, every: int | None = None,
               px_per_m: float = 150.0) -> Path:
    """A still of ``n`` poses from ``qpos_seq`` overlaid along the terrain (earlier poses
    lighter), like the paper's figure 7; saved as PNG.

    The poses are every ``every``-th frame from the first, or (by default) spread evenly over
    the whole sequence. Pick ``every`` so that the poses sample different phases of the gait:
    poses half a cycle apart look alike.
    """
    qpos_seq = np.atleast_2d(np.asarray(qpos_seq, dtype=np.float64))
    if len(qpos_seq) == 0 or n < 1:
        raise ValueError("gait_strip needs at least one pose and n >= 1")
    if every is not None and every >= 1 and (n - 1) * every < len(qpos_seq):
        picks = np.arange(n) * int(every)
    else:
        picks = np.unique(np.round(np.linspace(0, len(qpos_seq) - 1, n)).astype(int))
    data = mujoco.MjData(model)
    parts = body_parts(model)
    extents = []
    for k in picks:
        set_pose(model, data, qpos_seq[k])
        extents.append(_body_extent(model, data, parts))
    ext = np.array(extents)
    x0, x1 = ext[:, 0].min() - 0.5, ext[:, 1].max() + 0.5
    xs = np.linspace(x0, x1, 200)
    ground = profile.height_at(xs)
    z0 = min(ext[:, 2].min(), ground.min()) - 0.3
    z1 = ext[:, 3].max() + 0.2
    width_in = min(24.0, (x1 - x0) * px_per_m / 100.0)
    height_in = width_in * (z1 - z0) / (x1 - x0)
    fig = Figure(figsize=(width_in, height_in), dpi=100)
    fig.patch.set_facecolor(SKY_COLOR)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_axis_off()
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal")
    _draw_terrain(ax, profile, x0, x1, z0 - 1.0)
    for j, k in enumerate(picks):
        set_pose(model, data, qpos_seq[k])
        fade = 0.0 if len(picks) == 1 else 0.7 * (1.0 - j / (len(picks) - 1))
        _draw_biped(ax, model, data, parts, fade=fade, zorder=2.0 + j)
    return _save_figure(fig, path)


@functools.cache
def _pose_model() -> mujoco.MjModel:
    """A biped model for kinematics only (its height field is small and unused)."""
    from plaid.physics.biped import build_model

    return build_model(TerrainGrid(behind=1.0, length=4.0, flat_start=1.0), substeps=1)


def terrain_gallery(path: str | os.PathLike, seed: int = 0, length: float = 12.0,
                    names: Sequence[str] = terrains.PAPER_TERRAINS) -> Path:
    """One PNG with a panel per terrain (the paper's six by default): the first ``length``
    metres of ``terrain.generate(name, default_rng(seed), TerrainGrid())`` for each of ``names`` with the biped
    standing at x = 0 in the reference pose at phase 0; equal aspect, labelled."""
    grid = TerrainGrid()
    model = _pose_model()
    data = mujoco.MjData(model)
    parts = body_parts(model)
    gait = ReferenceGait()
    x0, x1 = -1.0, float(length)
    panels = []
    for name in names:
        profile = terrains.generate(name, np.random.default_rng(seed), grid)
        qpos = gait.qpos(0.0, x0=0.0, ground=float(profile.height_at(0.0)))[0]
        qpos[1] -= rest_height(model)
        xs = np.linspace(x0, x1, 400)
        z = profile.height_at(xs)
        z0, z1 = min(z.min(), 0.0) - 0.4, max(z.max(), qpos[1] + rest_height(model) + 0.9) + 0.4
        panels.append((name, profile, qpos, z0, z1))

    cols = 2 if len(panels) > 1 else 1
    rows = -(-len(panels) // cols)
    row_height = [max(p[4] - p[3] for p in panels[r * cols:(r + 1) * cols]) for r in range(rows)]
    width_in = 14.0
    panel_w = width_in / cols
    label_h = 0.35  # inches of title per row
    scale = panel_w * 0.96 / (x1 - x0)  # inches per metre
    height_in = sum(h * scale + label_h for h in row_height) + 0.1
    fig = Figure(figsize=(width_in, height_in), dpi=100)
    fig.patch.set_facecolor("white")
    top = height_in
    for r in range(rows):
        h_in = row_height[r] * scale
        top -= label_h
        for c in range(cols):
            i = r * cols + c
            if i >= len(panels):
                break
            name, profile, qpos, z0, z1 = panels[i]
            left = (c * panel_w + 0.02 * panel_w) / width_in
            ax = fig.add_axes((left, (top - h_in) / height_in, 0.96 * panel_w / width_in,
                               h_in / height_in))
            # centre the panel's own height range in the row's height
            pad = 0.5 * (row_height[r] - (z1 - z0))
            ax.set_xlim(x0, x1)
            ax.set_ylim(z0 - pad, z1 + pad)
            ax.set_aspect("equal")
            ax.set_facecolor(SKY_COLOR)
            ax.set_xticks([])
            ax.set_yticks([])
            for spine in ax.spines.values():
                spine.set_color((0.7, 0.7, 0.7))
            _draw_terrain(ax, profile, x0, x1, z0 - pad - 1.0)
            set_pose(model, data, qpos)
            _draw_biped(ax, model, data, parts, linewidth=0.4)
            ax.set_title(name, loc="left", fontsize=12, pad=4)
        top -= h_in
    return _save_figure(fig, path)


def animation_files(out_dir: str | os.PathLike, stem: str, fmt: str) -> dict[str, Path]:
    """The files of one rendered walk: ``{"animation": <stem>.<fmt>, "strip":
    <stem>_strip.png}`` in ``out_dir``."""
    out_dir = Path(out_dir)
    return {"animation": out_dir / f"{stem}.{fmt}", "strip": out_dir / f"{stem}_strip.png"}


def render_reference(task: str, out_dir: str | os.PathLike, seconds: float = 4.0,
                     fmt: str = "gif", seed: int = 0, width: int = 480, height: int | None = None,
                     strip_poses: int = 8, force: bool = False) -> dict[str, Path]:
    """Play the reference walk on the terrain ``task`` (generated from ``seed``) and write
    ``<out_dir>/reference_<task>.<fmt>`` and the strip ``<out_dir>/reference_<task>_strip.png``.

    Returns ``{"animation": path, "strip": path}``. ``height`` defaults to 9/16 of ``width``.
    Existing files are written over only where plaid wrote them, or with ``force``
    (:func:`plaid.outputs.check_outputs`).
    """
    from plaid.physics.biped import build_model

    fmt = fmt.lower().lstrip(".")
    if fmt not in ("gif", "mp4"):
        raise ValueError(f"unknown format {fmt!r}; use gif or mp4")
    height = int(round(width * 9 / 16)) if height is None else height
    check_animation(seconds, GIF_FPS if fmt == "gif" else MP4_FPS, width, height)
    files = animation_files(out_dir, f"reference_{task}", fmt)
    check_outputs(files.values(), force)
    grid = TerrainGrid()
    profile = terrains.generate(task, np.random.default_rng(seed), grid)
    model = build_model(grid, substeps=16)
    fps = GIF_FPS if fmt == "gif" else MP4_FPS
    gait = ReferenceGait()
    qpos = reference_qpos(gait, profile, seconds, fps, rest_height(model))
    view = SideView(model, width=width, height=height)
    frames = view.frames(qpos, profile)
    # strip poses 0.36 cycles apart cover the cycle (half a cycle apart they would look alike)
    gait_every = max(1, int(round(0.36 * gait.period * fps)))
    return {
        "animation": save_animation(frames, files["animation"], fps=fps),
        "strip": gait_strip(qpos, profile, model, files["strip"], n=strip_poses,
                            every=gait_every),
    }
