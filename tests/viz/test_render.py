"""Side-view rendering: frames, animations, strips and the terrain gallery."""

from __future__ import annotations

import time

import numpy as np
import pytest

from plaid.motion.reference import ReferenceGait
from plaid.physics import terrain as terrains
from plaid.physics.biped import build_model
from plaid.physics.terrain import TerrainGrid, TerrainProfile
from plaid.viz import render
from plaid.viz.render import (
    BODY_COLOR,
    FAR_COLOR,
    GROUND_COLOR,
    TRUNK_COLOR,
    SideView,
    gait_strip,
    reference_qpos,
    render_reference,
    save_animation,
    terrain_gallery,
)

GRID = TerrainGrid()


@pytest.fixture(scope="module")
def model():
    return build_model(GRID, substeps=16)


@pytest.fixture(scope="module")
def gait():
    return ReferenceGait()


@pytest.fixture(scope="module")
def flat():
    return TerrainProfile.flat(GRID)


def _near(img: np.ndarray, color, tol: int = 3) -> np.ndarray:
    target = np.round(np.asarray(color) * 255).astype(int)
    return (np.abs(img.astype(int) - target) <= tol).all(axis=-1)


def _body_mask(img: np.ndarray) -> np.ndarray:
    return _near(img, BODY_COLOR) | _near(img, TRUNK_COLOR) | _near(img, FAR_COLOR)


def _centroid_x(mask: np.ndarray) -> float:
    return float(np.nonzero(mask)[1].mean())


def test_frame_shape_dtype_and_content(model, gait, flat):
    view = SideView(model, width=320, height=180)
    qpos = reference_qpos(gait, flat, 0.1)[0]
    img = view.frame(qpos, flat)
    assert img.shape == (180, 320, 3) and img.dtype == np.uint8
    assert _near(img, GROUND_COLOR).sum() > 1000  # the ground
    assert _near(img, BODY_COLOR).sum() > 100  # the near-side limbs
    assert _near(img, FAR_COLOR).sum() > 100  # the far-side limbs
    # the ground is below the biped
    rows = np.nonzero(_near(img, GROUND_COLOR).any(axis=1))[0]
    body_rows = np.nonzero(_body_mask(img).any(axis=1))[0]
    assert rows.min() > body_rows.min()


def test_default_size_and_odd_sizes(model, gait, flat):
    qpos = reference_qpos(gait, flat, 0.1)[0]
    assert SideView(model).frame(qpos, flat).shape == (270, 480, 3)
    assert SideView(model, width=333, height=187).frame(qpos, flat).shape == (187, 333, 3)


def test_biped_moves_right_with_root_x(model, gait, flat):
    qpos = reference_qpos(gait, flat, 0.1)[0]
    moved = qpos.copy()
    moved[0] += 0.5
    fixed = SideView(model, width=480, height=270, window=4.0, x_center=0.5)
    a = _centroid_x(_body_mask(fixed.frame(qpos, flat)))
    b = _centroid_x(_body_mask(fixed.frame(moved, flat)))
    assert b - a == pytest.approx(0.5 * 480 / 4.0, abs=3)  # 0.5 m at 120 px/m
    # the default camera follows the root: the biped stays put, the ground moves
    follow = SideView(model, width=480, height=270)
    fa, fb = follow.frame(qpos, flat), follow.frame(moved, flat)
    assert _centroid_x(_body_mask(fb)) == pytest.approx(_centroid_x(_body_mask(fa)), abs=1)
    assert not np.array_equal(fa, fb)  # the distance marks on the ground have moved


def test_frame_rejects_wrong_qpos(model, flat):
    with pytest.raises(ValueError, match="qpos"):
        SideView(model).frame(np.zeros(5), flat)


def test_frame_reuses_artists_and_is_fast(model, gait, flat):
    view = SideView(model)
    qpos = reference_qpos(gait, flat, 1.0)
    view.frame(qpos[0], flat)
    patches = len(view._ax.patches)
    start = time.perf_counter()
    frames = view.frames(qpos[:20], flat)
    per_frame = (time.perf_counter() - start) / 20
    assert len(view._ax.patches) == patches
    assert per_frame < 0.1  # about 3-5 ms here; generous for slow machines
    assert not np.array_equal(frames[0], frames[10])


def test_reference_qpos_follows_terrain(model, gait):
    steps = terrains.generate("steps", np.random.default_rng(0), GRID)
    q = reference_qpos(gait, steps, 4.0, fps=30, rest_height=0.93)
    assert q.shape == (120, 14)
    t = np.arange(120) / 30
    np.testing.assert_allclose(q[:, 0], gait.config.speed * t)
    np.testing.assert_allclose(q[:, 1] + 0.93, gait.root_height(t / gait.period)
                               + steps.height_at(q[:, 0]), atol=1e-9)
    np.testing.assert_allclose(q[:, 3:], gait.joint_angles(t / gait.period))
    # the default rest height is the model's
    q2 = reference_qpos(gait, steps, 1.0)
    np.testing.assert_allclose(q2[:, 1], q[:30, 1], atol=1e-12)
    assert render.rest_height(model) == pytest.approx(0.93)


def test_reference_qpos_steps_over_gaps(gait):
    gaps = terrains.generate("gaps", np.random.default_rng(0), GRID)
    q = reference_qpos(gait, gaps, 10.0)
    assert gaps.height_at(q[:, 0]).min() < -0.8  # the root passes over pits...
    assert q[:, 1].min() > -0.2  # ...without dropping into them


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
    assert len(imageio.mimread(out["animation"])) == render.GIF_FPS
    _png(out["strip"])
    with pytest.raises(ValueError, match="unknown format"):
        render_reference("flat", tmp_path, fmt="avi")
    with pytest.raises(ValueError, match="unknown terrain"):
        render_reference("lava", tmp_path)


def test_env_render():
    from plaid.envs.single import BipedEnv

    env = BipedEnv("steps", render_mode="rgb_array")
    try:
        env.reset(seed=0)
        first = env.render()
        env.step(np.zeros(env.action_space.shape, np.float32))
        second = env.render()
        assert first.shape == (270, 480, 3) and first.dtype == np.uint8
        assert _near(first, GROUND_COLOR).any() and _near(first, BODY_COLOR).any()
        assert second.shape == first.shape
    finally:
        env.close()
