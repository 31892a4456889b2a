"""Terrain generators against the paper's ranges (section 8.5, and the released code's values).

Every statistic is measured from the generated heights only (not from the generators' internals),
so a generator that draws from the wrong range, or always returns a midpoint, fails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plaid.physics.terrain import (
    PAPER_TERRAINS,
    TerrainProfile,
    generate,
    make_config,
)
from plaid.physics.terrain.builtin import _incline

from terrain_grid import DX, GRID, start_index

SEEDS = range(30)


def _profile(name: str, seed: int, overrides: dict | None = None) -> TerrainProfile:
    config = make_config(name, overrides) if overrides is not None else None
    return generate(name, np.random.default_rng(seed), GRID, config)


def _features(profile: TerrainProfile) -> tuple[np.ndarray, np.ndarray]:
    """Positions and heights from the flat start on."""
    s = start_index(profile.grid)
    return profile.grid.x[s:], profile.heights[s:]


# --- determinism and layout -------------------------------------------------------------------


@pytest.mark.parametrize("name", PAPER_TERRAINS)
def test_same_seed_same_terrain_different_seed_different(name):
    a = _profile(name, 7).heights
    b = _profile(name, 7).heights
    c = _profile(name, 8).heights
    assert a.shape == (GRID.num_points,)
    np.testing.assert_array_equal(a, b)
    if name == "flat":
        np.testing.assert_array_equal(c, np.zeros(GRID.num_points))
    else:
        assert np.abs(a - c).max() > 0.01


@pytest.mark.parametrize("name", PAPER_TERRAINS)
def test_flat_behind_and_up_to_flat_start(name):
    for seed in range(3):
        p = _profile(name, seed)
        x = p.grid.x
        assert p.terrain == name
        assert np.all(np.isfinite(p.heights))
        np.testing.assert_array_equal(p.heights[x <= GRID.flat_start + 1e-9], 0.0)
        if name not in ("flat", "mixed"):  # mixed may begin with a flat piece
            # the features start within a couple of metres of the flat start (the longest first
            # flat piece is a gaps segment, <= 2.5 m)
            ahead = (x > GRID.flat_start) & (x < GRID.flat_start + 3.0)
            assert np.abs(p.heights[ahead]).max() > 0.01


# --- incline ----------------------------------------------------------------------------------


def _incline_angles(overrides: dict | None = None) -> np.ndarray:
    out = []
    for seed in SEEDS:
        x, z = _features(_profile("incline", seed, overrides))
        slope = np.diff(z) / np.diff(x)
        # one constant slope from the flat start to the end
        np.testing.assert_allclose(slope, slope[0], atol=1e-9)
        out.append(math.degrees(math.atan(slope[0])))
    return np.array(out)


def test_incline_angle_default_range():
    angles = _incline_angles()
    assert angles.min() >= 20.0 - 1e-9 and angles.max() <= 25.0 + 1e-9
    # the draws spread over the range, not a constant
    assert angles.min() < 21.0 and angles.max() > 24.0


def test_incline_custom_range_and_downhill():
    angles = _incline_angles({"angle_deg": [5.0, 10.0], "downhill_probability": 1.0})
    assert angles.max() <= -5.0 + 1e-9 and angles.min() >= -10.0 - 1e-9
    assert angles.max() > -6.0 and angles.min() < -9.0


def test_ramps_alternate_inclines_and_plateaus_by_hand():
    """ramp_length 1 m at 20 degrees, plateaus 0.5 m: up tan(20) over each metre, level over
    each half metre, continuous at every corner."""
    cfg = make_config("incline", {"angle_deg": [20.0, 20.0], "ramp_length": [1.0, 1.0],
                                  "plateau_length": [0.5, 0.5]})
    x = np.arange(0.0, 4.0 + DX / 2, DX)
    z = _incline(np.random.default_rng(0), x, cfg)
    rise = math.tan(math.radians(20.0))
    # corners at 1.0 (top), 1.5 (foot), 2.5 (top), 3.0 (foot)
    by_hand = np.interp(x, [0.0, 1.0, 1.5, 2.5, 3.0, 4.0],
                        [0.0, rise, rise, 2 * rise, 2 * rise, 3 * rise])
    np.testing.assert_allclose(z, by_hand, atol=1e-9)


def test_ramps_draw_each_incline_and_plateau_from_their_ranges():
    cfg = {"ramp_length": [6.0, 10.0], "plateau_length": [2.0, 5.0], "downhill_probability": 0.5}
    ramps, plateaus, angles = [], [], []
    for seed in SEEDS:
        x, z = _features(_profile("incline", seed, cfg))
        slope = np.degrees(np.arctan(np.diff(z) / DX))
        level = np.abs(slope) < 1e-6
        corners = np.flatnonzero(np.diff(level.astype(int)) != 0) + 1
        pieces = np.split(np.arange(len(slope)), corners)[:-1]  # the last piece is cut short
        for piece in pieces:
            length = len(piece) * DX
            (plateaus if level[piece[0]] else ramps).append(length)
            if not level[piece[0]]:
                assert np.ptp(slope[piece]) < 1e-6  # one angle per incline
                angles.append(slope[piece[0]])
    ramps, plateaus, angles = map(np.array, (ramps, plateaus, angles))
    assert ramps.min() >= 6.0 - DX and ramps.max() <= 10.0 + DX and np.ptp(ramps) > 3.0
    assert plateaus.min() >= 2.0 - DX and plateaus.max() <= 5.0 + DX and np.ptp(plateaus) > 2.0
    assert (np.abs(angles) >= 20.0 - 1e-6).all() and (np.abs(angles) <= 25.0 + 1e-6).all()
    assert (angles > 0).any() and (angles < 0).any()  # each incline its own direction


def test_an_endless_incline_draws_as_before():
    """ramp_length None (the default) is the paper's incline, from the same draws."""
    x = np.arange(0.0, 10.0, DX)
    rng = np.random.default_rng(4)
    angle = math.radians(rng.uniform(20.0, 25.0))
    z = _incline(np.random.default_rng(4), x, make_config("incline"))
    np.testing.assert_allclose(z, math.tan(angle) * x)


# --- steps ------------------------------------------------------------------------------------


def _steps_stats(overrides: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Flat segment lengths (m) and signed step heights (m) over SEEDS."""
    lengths, rises = [], []
    for seed in SEEDS:
        x, z = _features(_profile("steps", seed, overrides))
        d = np.diff(z)
        changes = np.flatnonzero(np.abs(d) > 1e-12)  # the rise happens between i and i + 1
        assert len(changes) > 50
        rises.append(d[changes])
        # flat pieces: from the flat start to the first step, then between steps (the last one
        # is cut short by the end of the grid)
        edges = np.concatenate([[x[0]], x[changes + 1]])
        lengths.append(np.diff(edges))
    return np.concatenate(lengths), np.concatenate(rises)


def test_steps_default_ranges_and_sharp():
    lengths, rises = _steps_stats()
    # sharp: each step is a single jump between two neighbouring samples, so every height
    # difference between neighbours is either 0 or a whole step of 5-15 cm (a ramp would show
    # differences smaller than 5 cm)
    assert np.abs(rises).min() >= 0.05 - 1e-9
    assert np.abs(rises).max() <= 0.15 + 1e-9
    assert lengths.min() >= 1.0 - DX - 1e-9
    assert lengths.max() <= 1.5 + DX + 1e-9
    # the spread covers the ranges
    assert lengths.min() < 1.05 and lengths.max() > 1.45
    assert np.abs(rises).min() < 0.06 and np.abs(rises).max() > 0.14
    # up and down, about equally often
    assert 0.4 < np.mean(rises > 0) < 0.6


def test_steps_custom_ranges():
    lengths, rises = _steps_stats(
        {"segment_length": (0.5, 0.7), "step_height": (0.2, 0.3), "up_probability": 1.0}
    )
    assert np.all(rises > 0)
    assert rises.min() >= 0.2 - 1e-9 and rises.max() <= 0.3 + 1e-9
    assert rises.min() < 0.21 and rises.max() > 0.29
    assert lengths.min() >= 0.5 - DX - 1e-9 and lengths.max() <= 0.7 + DX + 1e-9
    assert lengths.min() < 0.53 and lengths.max() > 0.67


# --- slopes -----------------------------------------------------------------------------------


def _slope_pieces(overrides: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Angles (deg) of the 10 cm pieces, and their changes (including from the flat start)."""
    per = int(round(0.1 / DX))
    angles, changes = [], []
    for seed in SEEDS:
        x, z = _features(_profile("slopes", seed, overrides))
        n = (len(z) - 1) // per
        d = np.diff(z)[: n * per].reshape(n, per)
        # each 10 cm piece is straight
        np.testing.assert_allclose(d, d[:, :1].repeat(per, axis=1), atol=1e-9)
        a = np.degrees(np.arctan(d[:, 0] / DX))
        angles.append(a)
        changes.append(np.diff(np.concatenate([[0.0], a])))
    return np.concatenate(angles), np.concatenate(changes)


def test_slopes_default_ranges():
    angles, changes = _slope_pieces()
    assert np.abs(changes).max() <= 20.0 + 1e-6
    assert np.abs(angles).max() <= 20.0 + 1e-6
    # spread: changes reach both ends of [-20, 20], the slope itself both bounds
    assert changes.min() < -19.0 and changes.max() > 19.0
    assert angles.min() < -19.0 and angles.max() > 19.0
    # not a constant slope: the angle changes at (almost) every piece
    assert np.mean(np.abs(changes) > 0.1) > 0.95
    # a uniform draw from [-20, 20] has a std of 11.5 deg (the fold at the bounds shrinks some)
    assert changes.std() > 8.0


def test_slopes_custom_ranges():
    angles, changes = _slope_pieces({"slope_change_deg": (-5.0, 5.0), "max_slope_deg": 10.0})
    assert np.abs(changes).max() <= 5.0 + 1e-6
    assert np.abs(angles).max() <= 10.0 + 1e-6
    assert changes.min() < -4.5 and changes.max() > 4.5
    assert angles.min() < -9.0 and angles.max() > 9.0


def test_slopes_zero_max_slope_is_flat():
    x, z = _features(_profile("slopes", 0, {"max_slope_deg": 0.0}))
    np.testing.assert_allclose(z, 0.0, atol=1e-12)


# --- gaps -------------------------------------------------------------------------------------


def _gaps_stats(overrides: dict | None = None):
    """Gap widths at the surface, gap depths, and the flat lengths before and between gaps."""
    widths, depths, flats = [], [], []
    for seed in SEEDS:
        x, z = _features(_profile("gaps", seed, overrides))
        below = z < -1e-9
        # the ground is either the surface (0) or a gap's bottom
        surface = np.abs(z) < 1e-12
        assert np.all(surface | below)
        edges = np.diff(below.astype(int))
        first = np.flatnonzero(edges == 1) + 1  # first bottom sample of each gap
        last = np.flatnonzero(edges == -1)  # last bottom sample of each gap
        assert not below[0] and not below[-1]
        assert len(first) == len(last) > 30
        # at the surface a gap spans from the last surface sample before it to the first after
        open_at = x[first - 1]
        close_at = x[last + 1]
        widths.append(close_at - open_at)
        for a, b in zip(first, last):
            bottom = z[a : b + 1]
            np.testing.assert_allclose(bottom, bottom[0], atol=1e-12)  # a flat bottom
            depths.append(-bottom[0])
        flats.append(np.diff(np.concatenate([[x[0]], np.ravel(np.c_[open_at, close_at])]))[::2])
    return np.concatenate(widths), np.array(depths), np.concatenate(flats)


def test_gaps_default_ranges():
    widths, depths, flats = _gaps_stats()
    assert widths.min() >= 0.25 - 1e-9 and widths.max() <= 0.30 + 1e-9
    assert depths.min() >= 0.85 - 1e-9 and depths.max() <= 0.90 + 1e-9
    assert flats.min() >= 2.0 - DX - 1e-9 and flats.max() <= 2.5 + DX + 1e-9
    assert widths.min() < 0.26 and widths.max() > 0.29
    assert depths.min() < 0.855 and depths.max() > 0.895
    assert flats.min() < 2.05 and flats.max() > 2.45
    # a 25 cm gap on a 2.5 cm grid has at least 9 samples below the surface: it is resolved
    assert widths.min() / DX >= 10 - 1e-6


def test_gaps_custom_ranges():
    widths, depths, flats = _gaps_stats(
        {"gap_width": (0.5, 0.6), "depth": (2.0, 3.0), "segment_length": (1.0, 1.2)}
    )
    assert widths.min() >= 0.5 - 1e-9 and widths.max() <= 0.6 + 1e-9
    assert depths.min() >= 2.0 - 1e-9 and depths.max() <= 3.0 + 1e-9
    assert flats.min() >= 1.0 - DX - 1e-9 and flats.max() <= 1.2 + DX + 1e-9
    assert widths.min() < 0.52 and widths.max() > 0.58
    assert depths.min() < 2.1 and depths.max() > 2.9
    assert flats.min() < 1.03 and flats.max() > 1.17


# --- mixed ------------------------------------------------------------------------------------


def _kinds_seen(z: np.ndarray) -> set[str]:
    """Which of the paper's terrains show up in a height profile, recognised by their features."""
    d = np.diff(z)
    slope = np.degrees(np.arctan(d / DX))
    kinds = set()
    if np.any(d < -0.8):
        kinds.add("gaps")  # a drop of 85-90 cm within one cell
    # a sharp 5-15 cm step with flat ground (at least 0.5 m) on both sides
    flat = np.abs(d) < 1e-12
    w = int(round(0.5 / DX))
    for i in np.flatnonzero((np.abs(d) >= 0.05 - 1e-9) & (np.abs(d) <= 0.15 + 1e-9)):
        if i >= w and i + w < len(d) and flat[i - w : i].all() and flat[i + 1 : i + 1 + w].all():
            kinds.add("steps")
            break

    def runs(mask: np.ndarray) -> int:
        best = cur = 0
        for m in mask:
            cur = cur + 1 if m else 0
            best = max(best, cur)
        return best

    # an incline: at least 3 m of one constant 20-25 deg slope
    steep = (np.abs(slope) >= 20 - 1e-6) & (np.abs(slope) <= 25 + 1e-6)
    const = np.concatenate([[False], np.abs(np.diff(d)) < 1e-9])
    if runs(steep & const) >= int(3.0 / DX):
        kinds.add("incline")
    # flat: at least 5 m dead level (longer than any flat piece of steps or gaps)
    if runs(flat) >= int(5.0 / DX):
        kinds.add("flat")
    # slopes: at least 2 m where the slope changes every 10 cm and is never steeper than 20 deg
    per = int(round(0.1 / DX))
    n = len(d) // per
    pieces = d[: n * per].reshape(n, per)
    straight = np.abs(pieces - pieces[:, :1]).max(axis=1) < 1e-9
    a = np.degrees(np.arctan(pieces[:, 0] / DX))
    changing = np.concatenate([[False], np.abs(np.diff(a)) > 0.05])
    if runs(straight & changing & (np.abs(a) <= 20 + 1e-6)) >= 20:
        kinds.add("slopes")
    return kinds


def test_kinds_detector_recognises_each_terrain():
    # the detector used below, checked on each pure terrain
    for kind in ("flat", "incline", "steps", "slopes", "gaps"):
        x, z = _features(_profile(kind, 3))
        seen = _kinds_seen(z)
        assert kind in seen, (kind, seen)
        if kind in ("steps", "gaps"):
            assert "incline" not in seen and "slopes" not in seen


def test_mixed_contains_several_kinds():
    union: set[str] = set()
    for seed in range(6):
        x, z = _features(_profile("mixed", seed))
        seen = _kinds_seen(z)
        assert len(seen) >= 3, (seed, seen)
        union |= seen
        # pieces join without jumps other than a terrain's own steps and gaps
        assert np.abs(np.diff(z)).max() <= 0.9 + 1e-9
    assert union == {"flat", "incline", "steps", "slopes", "gaps"}


def test_mixed_custom_terrains():
    cfg = make_config("mixed", {"terrains": ["gaps", "flat"], "segment_length": [6.0, 8.0]})
    assert cfg.terrains == ("gaps", "flat")
    # an older plaid's name for the field reads as the new one; both at once are refused
    assert make_config("mixed", {"kinds": ["gaps", "flat"], "segment_length": [6.0, 8.0]}) == cfg
    with pytest.raises(ValueError, match="mixed.kinds and mixed.terrains are both given"):
        make_config("mixed", {"kinds": ["gaps"], "terrains": ["flat"]})
    for seed in range(3):
        p = generate("mixed", np.random.default_rng(seed), GRID, cfg)
        x, z = _features(p)
        seen = _kinds_seen(z)
        assert seen <= {"gaps", "flat"} and "gaps" in seen
        assert set(np.round(np.unique(z[z > -0.5]), 12)) == {0.0}


def test_mixed_names_its_pieces_and_each_piece_is_of_its_terrain():
    cfg = make_config("mixed", {"terrains": ["incline", "flat"], "segment_length": [6.0, 10.0]})
    for seed in range(4):
        p = generate("mixed", np.random.default_rng(seed), GRID, cfg)
        starts = [s for s, _ in p.segments]
        assert starts[0] == pytest.approx(GRID.flat_start)
        lengths = np.diff(starts + [GRID.length])
        # 6-10 m each (a last piece too short to be a terrain joins the one before)
        assert np.all(lengths[:-1] >= 6.0 - DX) and np.all(lengths[:-1] <= 10.0 + DX)
        assert {k for _, k in p.segments} <= {"incline", "flat"}
        d = np.diff(p.heights) / DX
        for (a, kind), b in zip(p.segments, starts[1:] + [GRID.length]):
            i, j = np.searchsorted(GRID.x, [a + 0.05, b - 0.05])
            slope = np.degrees(np.arctan(d[i:j]))
            if kind == "flat":
                assert np.abs(slope).max() < 1e-6
            else:  # one constant 20-25 degree incline per piece
                assert 20 - 1e-6 <= slope.min() and slope.max() <= 25 + 1e-6
                assert np.ptp(slope) < 1e-6
    # a terrain of one kind has none; the same seed gives the same pieces
    assert generate("gaps", np.random.default_rng(0), GRID).segments == ()
    again = generate("mixed", np.random.default_rng(3), GRID, cfg)
    assert again.segments == p.segments
