"""Side-view rendering: frames, and the reference walk's playback."""

from __future__ import annotations

import time

import numpy as np
import pytest

from plaid.physics import terrain as terrains
from plaid.physics.terrain import TerrainGrid
from plaid.viz import render
from plaid.viz.render import (
    BODY_COLOR,
    FAR_COLOR,
    GROUND_COLOR,
    TRUNK_COLOR,
    SideView,
    reference_qpos,
)

GRID = TerrainGrid()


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


def test_env_render():
    from plaid.viz.env import make_biped_env

    env = make_biped_env("steps", render_mode="rgb_array")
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
