"""The side view's files: animations, gait strips, the terrain gallery, the reference walk."""

from __future__ import annotations

import numpy as np
import pytest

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
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.gif"]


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
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.mp4"]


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
    import imageio.v2 as imageio

    frame = np.full((8, 8, 3), 200, np.uint8)
    path = save_animation([frame, frame], tmp_path / "walk.gif")
    before = path.read_bytes()

    def broken(target, *args, **kwargs):
        with open(target, "wb") as f:
            f.write(b"half a gif")
        raise OSError("disk full")

    monkeypatch.setattr(imageio, "mimwrite", broken)
    with pytest.raises(OSError, match="disk full"):
        save_animation([frame] * 3, path)
    assert path.read_bytes() == before  # the old file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.gif"]  # no temp file left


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
    assert sorted(p.name for p in tmp_path.iterdir()) == ["strip.png"]


def test_terrain_gallery(tmp_path):
    path = terrain_gallery(tmp_path / "gallery" / "terrains.png", seed=3, length=8.0)
    img = _png(path)
    assert _near(img, GROUND_COLOR).sum() > 10000
    assert _near(img, BODY_COLOR).sum() > 6 * 20  # a biped in each panel
    assert sorted(p.name for p in path.parent.iterdir()) == ["terrains.png"]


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
