"""The terrain registry (plaid.physics.terrain.registry): bad names, fields and configs are
clear errors, a registered terrain works like a built-in one, levels scale the ranges, and a
config that cannot fit the height field is refused when it is made."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from plaid.physics import terrain as T
from plaid.physics.terrain import (
    PAPER_TERRAINS,
    TERRAINS,
    TerrainGrid,
    generate,
    make_config,
    register_terrain,
)

from terrain_grid import DX, GRID, start_index


def test_unknown_terrain_lists_known_names():
    with pytest.raises(ValueError) as err:
        generate("lava", np.random.default_rng(0))
    message = str(err.value)
    assert "lava" in message
    for name in PAPER_TERRAINS:
        assert name in message
    with pytest.raises(ValueError, match="lava"):
        make_config("lava")


def test_unknown_override_field_is_named():
    with pytest.raises(ValueError) as err:
        make_config("steps", {"step_hieght": (0.1, 0.2)})
    assert "step_hieght" in str(err.value)
    assert "step_height" in str(err.value)  # and the real fields are listed
    with pytest.raises(ValueError, match="angle"):
        make_config("flat", {"angle": 1.0})


@pytest.mark.parametrize(
    "name, overrides, field",
    [
        ("incline", {"angle_deg": (30.0, 20.0)}, "angle_deg"),
        ("incline", {"angle_deg": (20.0, 70.0)}, "angle_deg"),
        ("incline", {"downhill_probability": 1.5}, "downhill_probability"),
        ("incline", {"ramp_length": (5.0, 2.0)}, "ramp_length"),
        ("incline", {"ramp_length": (0.0, 2.0)}, "ramp_length"),
        ("incline", {"plateau_length": (-1.0, 2.0)}, "plateau_length"),
        ("steps", {"step_height": (-0.1, 0.1)}, "step_height"),
        ("steps", {"segment_length": (1.5, 1.0)}, "segment_length"),
        ("steps", {"up_probability": -0.1}, "up_probability"),
        ("slopes", {"segment_length": 0.0}, "segment_length"),
        ("slopes", {"max_slope_deg": 90.0}, "max_slope_deg"),
        ("gaps", {"gap_width": (0.3, 0.25)}, "gap_width"),
        ("gaps", {"depth": (-1.0, 0.5)}, "depth"),
        ("mixed", {"terrains": ("mixed",)}, "mixed.terrains"),
        ("mixed", {"terrains": ()}, "mixed.terrains"),
    ],
)
def test_out_of_range_config_names_the_field(name, overrides, field):
    with pytest.raises(ValueError, match=field):
        make_config(name, overrides)


def test_wrong_config_type_is_rejected():
    with pytest.raises(TypeError):
        generate("steps", np.random.default_rng(0), GRID, make_config("gaps"))


def test_terrain_beyond_height_field_range_is_rejected():
    # a 20-25 deg incline over 158 m rises at least 57 m
    small = TerrainGrid(z_min=-1.0, z_max=10.0)
    with pytest.raises(ValueError, match="z_max"):
        generate("incline", np.random.default_rng(0), small)
    # going down 57 m past z_min = -1
    with pytest.raises(ValueError, match="z_min"):
        generate("incline", np.random.default_rng(0), small,
                 make_config("incline", {"downhill_probability": 1.0}))
    # gaps 85-90 cm deep do not fit above z_min = -0.5
    with pytest.raises(ValueError):
        generate("gaps", np.random.default_rng(0), TerrainGrid(z_min=-0.5))
    # the default grid holds every paper terrain
    generate("incline", np.random.default_rng(0), GRID, make_config("incline", {"angle_deg": (25, 25)}))


@dataclasses.dataclass(frozen=True)
class _WaveConfig:
    amplitude: float = 0.1
    wavelength: float = 2.0


def _wave(rng: np.random.Generator, x: np.ndarray, cfg: _WaveConfig) -> np.ndarray:
    shift = rng.uniform(0.0, 1.0)
    return cfg.amplitude * (np.sin(2 * np.pi * ((x - x[0]) / cfg.wavelength + shift))
                            - np.sin(2 * np.pi * shift))


def test_register_terrain_makes_a_usable_terrain():
    assert "wave" not in TERRAINS
    try:
        register_terrain("wave", _wave, _WaveConfig)
        assert "wave" in TERRAINS
        cfg = make_config("wave", {"amplitude": 0.3})
        assert cfg == _WaveConfig(amplitude=0.3)
        p = generate("wave", np.random.default_rng(5), GRID, cfg)
        assert p.terrain == "wave"
        # the same as calling the generator on the samples past the flat start
        s = start_index()
        expected = _wave(np.random.default_rng(5), GRID.x[s:], cfg)
        np.testing.assert_allclose(p.heights[s:], expected, atol=1e-12)
        np.testing.assert_array_equal(p.heights[:s], 0.0)
        assert np.abs(p.heights).max() > 0.5  # amplitude 0.3: peak-to-peak 0.6
        # the default config is used when none is given
        d = generate("wave", np.random.default_rng(5), GRID)
        assert np.abs(d.heights).max() <= 0.2 + 1e-9
        # and the unknown-name error now lists it
        with pytest.raises(ValueError, match="wave"):
            generate("nope", np.random.default_rng(0))
        # mixed can draw from it
        mixed = make_config("mixed", {"terrains": ("wave",)})
        m = generate("mixed", np.random.default_rng(1), GRID, mixed)
        assert np.abs(np.diff(m.heights)).max() < 0.3 * 2 * np.pi / 2.0 * DX + 1e-9
        assert np.ptp(m.heights) > 0.3
    finally:
        TERRAINS.pop("wave", None)
    assert "wave" not in TERRAINS
    with pytest.raises(ValueError, match="wave"):
        generate("wave", np.random.default_rng(0))


def test_register_terrain_rejects_bad_names_and_configs():
    with pytest.raises(ValueError):
        register_terrain("my terrain", _wave, _WaveConfig)
    with pytest.raises(ValueError):
        register_terrain("", _wave, _WaveConfig)
    with pytest.raises(TypeError):
        register_terrain("wave2", _wave, dict)
    assert "my terrain" not in TERRAINS and "wave2" not in TERRAINS
    assert set(PAPER_TERRAINS) <= set(T.TERRAINS)


def test_levels_scale_each_terrains_ranges_by_hand():
    half = {name: T.config_at_level(name, make_config(name), 0.5)
            for name in ("incline", "steps", "slopes", "gaps")}
    assert half["incline"].angle_deg == (10.0, 12.5)
    assert half["steps"].step_height == pytest.approx((0.025, 0.075))
    assert half["steps"].segment_length == (1.0, 1.5)  # only the difficulty scales
    assert half["slopes"].slope_change_deg == (-10.0, 10.0)
    assert half["slopes"].max_slope_deg == 10.0
    assert half["gaps"].depth == pytest.approx((0.425, 0.45))
    assert half["gaps"].gap_width == (0.25, 0.30)  # a narrow deep slot is no easier
    assert T.config_at_level("incline", make_config("incline"), 0.0).angle_deg == (0.0, 0.0)
    # a user's terrain_params are the full range the levels scale
    steep = make_config("incline", {"angle_deg": [30, 40]})
    assert T.config_at_level("incline", steep, 0.25).angle_deg == (7.5, 10.0)


def test_level_one_and_terrains_without_levels_are_unchanged():
    for name in ("flat", "incline", "steps", "slopes", "gaps", "mixed"):
        cfg = make_config(name)
        assert T.config_at_level(name, cfg, 1.0) is cfg
    assert T.config_at_level("mixed", make_config("mixed"), 0.3) == make_config("mixed")
    assert not T.has_levels("flat") and not T.has_levels("mixed") and T.has_levels("gaps")
    with pytest.raises(ValueError, match="level"):
        T.config_at_level("incline", make_config("incline"), 1.5)


def test_a_registered_terrain_can_declare_its_levels():
    def at_level(cfg: _WaveConfig, level: float) -> _WaveConfig:
        return dataclasses.replace(cfg, amplitude=cfg.amplitude * level)

    try:
        register_terrain("wave", _wave, _WaveConfig, at_level)
        assert T.has_levels("wave")
        low = T.config_at_level("wave", _WaveConfig(amplitude=0.4), 0.25)
        assert low == _WaveConfig(amplitude=0.1)
        p = generate("wave", np.random.default_rng(5), GRID, low)
        assert np.abs(p.heights).max() <= 0.2 + 1e-9
        with pytest.raises(TypeError, match="at_level"):
            register_terrain("wave", _wave, _WaveConfig, at_level=3)
    finally:
        TERRAINS.pop("wave", None)


def test_an_incline_that_cannot_fit_the_height_field_is_an_error_when_the_config_is_made():
    from plaid.envs.config import EnvConfig

    # 25 degrees down over 158 m reaches -73.7 m, below the default z_min of -40 m
    with pytest.raises(ValueError, match=r"\[-73.68, 0.00\].*z_min=-40.0"):
        EnvConfig(terrain="incline", terrain_params={"downhill_probability": 1.0})
    with pytest.raises(ValueError, match="z_max=110.0"):
        EnvConfig(terrain="incline", terrain_params={"angle_deg": [40, 45]})
    # a deeper grid holds it, and every default terrain fits
    EnvConfig(terrain="incline", terrain_params={"downhill_probability": 1.0},
              grid=TerrainGrid(z_min=-80.0))
    for name in ("flat", "incline", "steps", "slopes", "gaps", "mixed"):
        EnvConfig(terrain=name)
