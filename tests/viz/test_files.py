"""The side view's files: animations, gait strips, the terrain gallery, the reference walk."""

from __future__ import annotations

import numpy as np
import pytest

from plaid.outputs import RECORD
from plaid.physics import terrain as terrains
from plaid.physics.terrain import TerrainGrid
from plaid.viz import files
from plaid.viz.files import gait_strip, render_reference, save_animation, terrain_gallery
from plaid.viz.render import BODY_COLOR, GROUND_COLOR, SideView, reference_qpos

GRID = TerrainGrid()


def _near(img: np.ndarray, color, tol: int = 3) -> np.ndarray:
    target = np.round(np.asarray(color) * 255).astype(int)
    return (np.abs(img.astype(int) - target) <= tol).all(axis=-1)


def test_save_gif_reads_back(tmp_path, model, gait, flat):
    import imageio.v2 as imageio

    view = SideView(model, width=160, height=90)
    frames = view.frames(reference_qpos(gait, flat, 0.5, fps=20), flat)
    path = save_animation(frames, tmp_path / "walk.gif")
    assert path == tmp_path / "walk.gif"
    back = imageio.mimread(path)
    assert len(back) == 10 and back[0].shape[:2] == (90, 160)
    assert sorted(p.name for p in tmp_path.iterdir()) == [RECORD, "walk.gif"]


def test_gif_keeps_a_few_colours_exactly(tmp_path):
    """Frames of four colours, each in its own 8-level cell: one palette holds them all, and
    every pixel reads back as it was written, in every frame."""
    import imageio.v2 as imageio

    colors = np.array([[237, 242, 250], [96, 120, 80], [200, 60, 40], [20, 20, 30]], np.uint8)
    rng = np.random.default_rng(0)
    frames = [colors[rng.integers(0, 4, size=(12, 20))] for _ in range(7)]
    palette = files.gif_palette(frames)
    assert sorted(map(tuple, palette.tolist())) == sorted(map(tuple, colors.tolist()))
    path = save_animation(frames, tmp_path / "four.gif", fps=25)
    back = imageio.mimread(path)
    assert len(back) == 7
    for got, want in zip(back, frames):
        np.testing.assert_array_equal(np.asarray(got)[..., :3], want)
    assert imageio.get_reader(path).get_meta_data()["duration"] == 40  # 4 cs: 25 fps


def test_palette_indices_by_hand():
    """A pixel takes the palette colour nearest its 8-level cell's centre: (100, 100, 100)
    is in the cell centred on 100 (nearer black), (130, 130, 130) in the one on 132 (nearer
    white: 123 against 132 from each end)."""
    palette = np.array([[0, 0, 0], [255, 255, 255]], np.uint8)
    frame = np.array([[[100, 100, 100], [130, 130, 130]],
                      [[255, 0, 0], [0, 0, 0]]], np.uint8)
    (idx,) = files.palette_indices([frame], palette)
    # (255, 0, 0): centre (252, 4, 4), 252^2 + 2 * 4^2 from black, 3^2 + 2 * 251^2 from white
    np.testing.assert_array_equal(idx, [[0, 1], [0, 0]])


def test_save_mp4_reads_back(tmp_path, model, gait, flat):
    import imageio.v2 as imageio

    view = SideView(model, width=161, height=91)  # odd sizes are padded for H.264
    frames = view.frames(reference_qpos(gait, flat, 0.5, fps=20), flat)
    path = save_animation(frames, tmp_path / "walk.mp4", fps=20)
    reader = imageio.get_reader(path)
    try:
        assert reader.count_frames() == 10
        assert reader.get_data(0).shape[:2] == (92, 162)
    finally:
        reader.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == [RECORD, "walk.mp4"]


def test_save_animation_rejects_bad_input(tmp_path):
    frame = np.zeros((8, 8, 3), np.uint8)
    with pytest.raises(ValueError, match="gif or .mp4"):
        save_animation([frame], tmp_path / "walk.avi")
    with pytest.raises(ValueError, match="no frames"):
        save_animation([], tmp_path / "walk.gif")
    with pytest.raises(ValueError, match="one size"):
        save_animation([frame, np.zeros((4, 4, 3), np.uint8)], tmp_path / "walk.gif")
    assert list(tmp_path.iterdir()) == []


def test_writes_are_atomic(tmp_path, monkeypatch):
    frame = np.full((8, 8, 3), 200, np.uint8)
    path = save_animation([frame, frame], tmp_path / "walk.gif")
    before = path.read_bytes()

    def broken(target, *args, **kwargs):
        with open(target, "wb") as f:
            f.write(b"half a gif")
        raise OSError("disk full")

    monkeypatch.setattr(files, "_write_gif", broken)
    with pytest.raises(OSError, match="disk full"):
        save_animation([frame] * 3, path)
    assert path.read_bytes() == before  # the old file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == [RECORD, "walk.gif"]  # no temp file left


def _png(path):
    import imageio.v2 as imageio

    img = imageio.imread(path)[..., :3]
    assert img.ndim == 3 and img.shape[0] > 50 and img.shape[1] > 100
    colours = np.unique(img.reshape(-1, 3), axis=0)
    assert len(colours) > 20  # terrain, sky, biped, edges
    return img


def test_gait_strip(tmp_path, model, gait):
    steps = terrains.generate("steps", np.random.default_rng(1), GRID)
    qpos = reference_qpos(gait, steps, 3.0)
    path = gait_strip(qpos, steps, model, tmp_path / "strip.png", n=6)
    img = _png(path)
    assert img.shape[1] > 1.5 * img.shape[0]  # a strip: wider than tall
    assert _near(img, GROUND_COLOR).sum() > 1000
    assert _near(img, BODY_COLOR).sum() > 100  # the last pose at full colour
    assert sorted(p.name for p in tmp_path.iterdir()) == [RECORD, "strip.png"]


def test_terrain_gallery(tmp_path):
    path = terrain_gallery(tmp_path / "gallery" / "terrains.png", seed=3, length=8.0)
    img = _png(path)
    assert _near(img, GROUND_COLOR).sum() > 10000
    assert _near(img, BODY_COLOR).sum() > 6 * 20  # a biped in each panel
    assert sorted(p.name for p in path.parent.iterdir()) == [RECORD, "terrains.png"]


def test_render_reference(tmp_path):
    import imageio.v2 as imageio

    out = render_reference("gaps", tmp_path, seconds=1.0, fmt="gif", width=160)
    assert out == {"animation": tmp_path / "reference_gaps.gif",
                   "strip": tmp_path / "reference_gaps_strip.png"}
    assert len(imageio.mimread(out["animation"])) == files.GIF_FPS
    _png(out["strip"])
    with pytest.raises(ValueError, match="unknown format"):
        render_reference("flat", tmp_path, fmt="avi")
    with pytest.raises(ValueError, match="unknown terrain"):
        render_reference("lava", tmp_path)
