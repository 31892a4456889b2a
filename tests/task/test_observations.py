"""The observation layout and terrain sampling, against hand-computed values."""

import numpy as np

from plaid.task import observations as O


def test_layout_is_the_documented_one():
    assert (O.ROOT_HEIGHT.start, O.ROOT_HEIGHT.stop) == (0, 1)
    assert (O.BODY_POSITIONS.start, O.BODY_POSITIONS.stop) == (1, 25)
    assert (O.BODY_VELOCITIES.start, O.BODY_VELOCITIES.stop) == (25, 49)
    assert (O.PHASE.start, O.PHASE_ONE_HOT.start, O.PHASE_ONE_HOT.stop) == (49, 50, 54)
    assert (O.TERRAIN.start, O.TERRAIN.stop, O.OBS_SIZE) == (54, 104, 104)
    assert O.CHARACTER_SIZE == 54
    assert O.TERRAIN_OFFSETS[0] == -0.5 and O.TERRAIN_OFFSETS[-1] == 3.0
    assert len(O.TERRAIN_OFFSETS) == 50


def test_sample_heights_interpolates_linearly_and_clamps():
    heights = np.array([[0.0, 1.0, 3.0, 3.0], [0.0, -2.0, -2.0, 0.0]])
    x = np.array([[-1.0, 0.05, 0.15, 9.0], [0.1, 0.25, 0.3, 0.0]])
    # grid: x_min = -0.0, dx = 0.1 -> samples at 0, 0.1, 0.2, 0.3
    got = O.sample_heights(heights, slice(None), 0.0, 0.1, x)
    np.testing.assert_allclose(got, [[0.0, 0.5, 2.0, 3.0], [-2.0, -1.0, 0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(O.sample_heights(heights, np.array([1]), 0.0, 0.1, x[1:]),
                               [[-2.0, -1.0, 0.0, 0.0]], atol=1e-12)


def test_observe_fills_each_slice():
    n = 2
    root = np.array([[1.0, 0.9], [2.0, 1.2]])
    body_pos = root[:, None, :] + np.arange(24, dtype=float).reshape(1, 12, 2) * 0.01
    body_vel = np.full((n, 12, 2), 0.5)
    phase = np.array([0.3, 1.8])  # the second wraps to 0.8
    terrain = np.tile(np.linspace(0, 1, 50), (n, 1))
    ground = np.array([0.1, 0.2])
    out = O.observe(np.zeros((n, 104)), root, body_pos, body_vel, phase, terrain, ground)
    np.testing.assert_allclose(out[:, 0], [0.8, 1.0])
    np.testing.assert_allclose(out[0, 1:25], np.arange(24) * 0.01)
    np.testing.assert_allclose(out[:, 25:49], 0.5)
    np.testing.assert_allclose(out[:, 49], [0.3, 0.8])
    np.testing.assert_array_equal(out[:, 50:54], [[0, 1, 0, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(out[1, 54:], np.linspace(0, 1, 50) - 0.2)
