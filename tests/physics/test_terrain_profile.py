"""The terrain grid and profiles, and the surface a foot stands on (the sink termination's;
plaid.physics.terrain.profile)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plaid.physics import terrain as T
from plaid.physics.terrain import TerrainGrid, TerrainProfile
from plaid.physics.terrain.profile import _sliding

from terrain_grid import DX, GRID, start_index


def test_grid_covers_an_episode_at_paper_resolution():
    # 100 s at 1.5 m/s plus a 3 m look-ahead
    assert GRID.length >= 100 * 1.5 + 3.0
    assert GRID.dx <= 0.025 + 1e-12
    x = GRID.x
    assert x[0] == pytest.approx(-GRID.behind)
    assert x[-1] == pytest.approx(GRID.length)
    np.testing.assert_allclose(np.diff(x), GRID.dx, atol=1e-9)
    assert len(x) == GRID.num_points == round((GRID.behind + GRID.length) / GRID.dx) + 1
    # a 25 deg incline over the whole length fits the height field's range
    assert math.tan(math.radians(25)) * GRID.length < GRID.z_max


def test_height_at_interpolates_linearly():
    x = GRID.x
    h = np.zeros_like(x)
    i = start_index() + 10
    h[i] = 1.0
    p = TerrainProfile(GRID, h, "custom")
    assert p.height_at(x[i]) == pytest.approx(1.0)
    assert p.height_at(x[i] - 0.25 * DX) == pytest.approx(0.75)
    assert p.height_at(x[i] + 0.5 * DX) == pytest.approx(0.5)
    assert p.height_at(x[i] + 2 * DX) == pytest.approx(0.0)


@pytest.mark.parametrize(
    "kwargs", [{"dx": 0.0}, {"behind": -1.0}, {"length": 0.0}, {"flat_start": 200.0},
               {"z_min": 1.0}, {"z_max": -1.0}]
)
def test_bad_grid_is_rejected(kwargs):
    with pytest.raises(ValueError):
        TerrainGrid(**kwargs)


def test_surface_fills_gaps_to_their_rim_by_hand():
    z = np.zeros(40)
    z[10:20] = -0.9  # a 25 cm gap on the 2.5 cm grid
    z[25:27] = -0.3
    np.testing.assert_array_equal(T.surface(z, 0.025), np.zeros(40))
    wide = np.zeros(60)
    wide[5:35] = -1.0  # 75 cm: wider than the 50 cm window, so it is ground, not a gap
    np.testing.assert_array_equal(T.surface(wide, 0.025), wide)


def test_surface_leaves_steps_and_inclines_and_fills_a_valley_by_its_bound():
    x = np.arange(200) * 0.025
    step = np.where(x > 1.0, 0.2, 0.0) + np.where(x > 3.0, -0.35, 0.0)
    np.testing.assert_array_equal(T.surface(step, 0.025), step)
    ramp = x * np.tan(np.radians(25.0))
    np.testing.assert_allclose(T.surface(ramp, 0.025), ramp, atol=1e-12)
    # a V of +-20 degrees fills at its crease by window/2 * tan(20) = 0.25 * 0.364 = 9.1 cm
    valley = np.abs(x - 2.5) * np.tan(np.radians(20.0))
    fill = T.surface(valley, 0.025) - valley
    assert fill.min() >= 0.0
    np.testing.assert_allclose(fill.max(), 0.25 * np.tan(np.radians(20.0)), rtol=1e-9)


def test_surface_of_a_gaps_terrain_is_its_surface_level():
    profile = T.generate("gaps", np.random.default_rng(3))
    assert profile.heights.min() < -0.8
    np.testing.assert_array_equal(T.surface(profile.heights, profile.grid.dx), 0.0)
    # rows of a batch are closed one by one
    both = np.stack([profile.heights, np.zeros_like(profile.heights)])
    np.testing.assert_array_equal(T.surface(both, profile.grid.dx), 0.0)


def test_surface_equals_the_closing_of_each_window_computed_sample_by_sample():
    """The log2(k)-pass window max and min give the direct per-window reduction's numbers, for
    odd and even windows, windows of 1 and longer than a power of 2."""
    rng = np.random.default_rng(7)
    z = rng.normal(size=(2, 90))
    for k in (1, 2, 3, 4, 5, 8, 9, 21, 33):
        direct = np.array([[row[i:i + k].max() for i in range(90 - k + 1)] for row in z])
        np.testing.assert_array_equal(_sliding(z, k, np.maximum), direct)
        direct = np.array([[row[i:i + k].min() for i in range(90 - k + 1)] for row in z])
        np.testing.assert_array_equal(_sliding(z, k, np.minimum), direct)
    # the closing itself, by hand (dx 1, window 3): a hole 1 sample wide fills, one 3 wide stays
    h = np.array([0.0, -1.0, 0.0, 0.0, -2.0, -2.0, -2.0, 0.0, 0.0])
    np.testing.assert_array_equal(T.surface(h, 1.0, 3.0), [0, 0, 0, 0, -2, -2, -2, 0, 0])


def test_terrain_at_names_the_piece_under_a_position():
    p = TerrainProfile(GRID, np.zeros(GRID.num_points), "mixed",
                       ((2.0, "incline"), (9.0, "gaps"), (15.5, "incline")))
    # before the first piece (the flat start) is the first piece's; each piece from its start
    assert [p.terrain_at(x) for x in (-3.0, 0.0, 2.0, 8.99, 9.0, 15.49, 15.5, 150.0)] == \
        ["incline", "incline", "incline", "incline", "gaps", "gaps", "incline", "incline"]
    # a terrain of one kind has no pieces: its own name everywhere
    assert TerrainProfile.flat(GRID).terrain_at(40.0) == "flat"
    assert TerrainProfile(GRID, np.zeros(GRID.num_points), "gaps").terrain_at(1.0) == "gaps"
