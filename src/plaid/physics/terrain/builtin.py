"""The paper's terrains (section 8.5): their config dataclasses, their pure generators, how
each scales with a difficulty level, and their registration."""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from plaid.physics.terrain.profile import Range, _check, _check_range
from plaid.physics.terrain.registry import (FlatConfig, Segments, register_terrain,
                                            split_segments, terrain_spec)


@dataclass(frozen=True)
class InclineConfig:
    """A constant slope from the end of the flat start."""

    angle_deg: Range = (20.0, 25.0)
    """Slope angle (degrees), drawn uniformly per episode."""
    downhill_probability: float = 0.0
    """Probability that the incline goes down instead of up."""
    ramp_length: Range | None = None
    """Length of each incline (m along the ground's x), drawn per incline; None: one incline to
    the end of the terrain (the paper's). With a range, inclines alternate with level plateaus,
    each incline with its own angle and direction: a terrain that has tops (and feet) of
    inclines, as mixed terrain does."""
    plateau_length: Range = (2.0, 5.0)
    """Length of the level ground between two inclines (m), when ``ramp_length`` is set."""

    def __post_init__(self) -> None:
        _check_range("incline.angle_deg", self.angle_deg, 0.0, 60.0)
        _check(0 <= self.downhill_probability <= 1, "incline.downhill_probability",
               self.downhill_probability, "in [0, 1]")
        if self.ramp_length is not None:
            _check_range("incline.ramp_length", self.ramp_length, 0.1)
        _check_range("incline.plateau_length", self.plateau_length, 0.0)


@dataclass(frozen=True)
class StepsConfig:
    """Flat segments separated by sharp steps."""

    segment_length: Range = (1.0, 1.5)
    """Length of each flat segment (m)."""
    step_height: Range = (0.05, 0.15)
    """Height of each step (m)."""
    up_probability: float = 0.5
    """Probability that a step goes up (else down)."""

    def __post_init__(self) -> None:
        _check_range("steps.segment_length", self.segment_length, 0.1)
        _check_range("steps.step_height", self.step_height, 0.0, 1.0)
        _check(0 <= self.up_probability <= 1, "steps.up_probability", self.up_probability,
               "in [0, 1]")


@dataclass(frozen=True)
class SlopesConfig:
    """Every ``segment_length`` the slope changes by a random angle, within +-max_slope_deg."""

    segment_length: float = 0.1
    """Length of each constant-slope piece (m)."""
    slope_change_deg: Range = (-20.0, 20.0)
    """Change of the slope angle from one piece to the next (degrees)."""
    max_slope_deg: float = 20.0
    """The slope angle stays within +-max_slope_deg (degrees), reflected at the bounds."""

    def __post_init__(self) -> None:
        _check(self.segment_length > 0, "slopes.segment_length", self.segment_length, "> 0")
        _check_range("slopes.slope_change_deg", self.slope_change_deg, -89.0, 89.0)
        _check(0 <= self.max_slope_deg < 90, "slopes.max_slope_deg", self.max_slope_deg,
               "in [0, 90)")


@dataclass(frozen=True)
class GapsConfig:
    """Gaps separated by flat segments."""

    gap_width: Range = (0.25, 0.30)
    """Width of each gap at the surface (m)."""
    segment_length: Range = (2.0, 2.5)
    """Length of the flat ground between gaps (m)."""
    depth: Range = (0.85, 0.9)
    """Depth of each gap (m), as in the released code."""

    def __post_init__(self) -> None:
        _check_range("gaps.gap_width", self.gap_width, 0.0)
        _check_range("gaps.segment_length", self.segment_length, 0.0)
        _check_range("gaps.depth", self.depth, 0.0)


@dataclass(frozen=True)
class MixedConfig:
    """Segments of other terrains, each chosen at random."""

    moved_fields: ClassVar[dict[str, str]] = {"kinds": "terrains"}
    """Fields an older plaid named otherwise (``plaid.compat``): ``kinds`` is ``terrains``."""

    terrains: tuple[str, ...] = ("flat", "incline", "steps", "slopes", "gaps")
    """The terrains to draw segments from (each with its own default config)."""
    segment_length: Range = (6.0, 10.0)
    """Length of each segment (m)."""

    def __post_init__(self) -> None:
        _check(len(self.terrains) > 0 and "mixed" not in self.terrains, "mixed.terrains",
               self.terrains, "a non-empty list of terrains other than mixed")
        _check_range("mixed.segment_length", self.segment_length, 0.1)


def _snap(value: float, dx: float) -> float:
    """Round a length to whole grid cells, so that features start and end on samples."""
    return max(dx, round(value / dx) * dx)


def _flat(rng: np.random.Generator, x: np.ndarray, cfg: FlatConfig) -> np.ndarray:
    return np.zeros_like(x)


def _incline_gradient(rng: np.random.Generator, cfg: InclineConfig) -> float:
    angle = math.radians(rng.uniform(*cfg.angle_deg))
    sign = -1.0 if rng.uniform() < cfg.downhill_probability else 1.0
    return sign * math.tan(angle)


def _incline(rng: np.random.Generator, x: np.ndarray, cfg: InclineConfig) -> np.ndarray:
    if cfg.ramp_length is None:
        return _incline_gradient(rng, cfg) * (x - x[0])
    # inclines and plateaus in turn: each grid interval takes its piece's gradient, and the
    # heights are their running sum, so the ground is continuous at every corner
    dx = x[1] - x[0]
    edges, gradients, end = [], [], x[0]
    while end < x[-1]:
        for length, gradient in ((cfg.ramp_length, None), (cfg.plateau_length, 0.0)):
            end += _snap(rng.uniform(*length), dx)
            edges.append(end)
            gradients.append(_incline_gradient(rng, cfg) if gradient is None else gradient)
    middles = 0.5 * (x[1:] + x[:-1])
    per_interval = np.asarray(gradients)[np.searchsorted(np.asarray(edges), middles)]
    return np.concatenate([[0.0], np.cumsum(per_interval * dx)])


def _segments(rng: np.random.Generator, lengths: Range, span: float, dx: float,
              extra: float = 0.0) -> np.ndarray:
    """Enough snapped segment lengths drawn from ``lengths`` to cover ``span`` metres."""
    count = int(span / max(min(lengths[0], lengths[1]) + extra, dx)) + 2
    return np.maximum(dx, np.round(rng.uniform(*lengths, size=count) / dx) * dx)


def _steps(rng: np.random.Generator, x: np.ndarray, cfg: StepsConfig) -> np.ndarray:
    dx = x[1] - x[0]
    edges = x[0] + np.cumsum(_segments(rng, cfg.segment_length, x[-1] - x[0], dx))
    up = rng.uniform(size=len(edges)) < cfg.up_probability
    rise = np.where(up, 1.0, -1.0) * rng.uniform(*cfg.step_height, size=len(edges))
    levels = np.concatenate([[0.0], np.cumsum(rise)])
    # a sample on or past an edge is on the next level
    return levels[np.searchsorted(edges - 1e-9, x, side="right")]


def _slopes(rng: np.random.Generator, x: np.ndarray, cfg: SlopesConfig) -> np.ndarray:
    n = int(math.ceil((x[-1] - x[0]) / cfg.segment_length)) + 1
    change = np.radians(rng.uniform(*cfg.slope_change_deg, size=n - 1))
    # The slope angle walks by the drawn changes and is reflected back into [-limit, limit]
    # (a fold, which never makes a change larger than the one drawn).
    limit = math.radians(cfg.max_slope_deg)
    if limit > 0:
        walk = np.mod(np.cumsum(change) + limit, 4 * limit)
        angles = limit - np.abs(walk - 2 * limit)
    else:
        angles = np.zeros(n - 1)
    knots_x = x[0] + cfg.segment_length * np.arange(n)
    knots_z = np.concatenate([[0.0], np.cumsum(cfg.segment_length * np.tan(angles))])
    return np.interp(x, knots_x, knots_z)


def _gaps(rng: np.random.Generator, x: np.ndarray, cfg: GapsConfig) -> np.ndarray:
    dx = x[1] - x[0]
    flat = _segments(rng, cfg.segment_length, x[-1] - x[0], dx, extra=cfg.gap_width[0])
    width = np.maximum(dx, np.round(rng.uniform(*cfg.gap_width, size=len(flat)) / dx) * dx)
    depth = rng.uniform(*cfg.depth, size=len(flat))
    start = x[0] + np.cumsum(flat) + np.cumsum(width) - width
    keep = start + width <= x[-1]
    start, width, depth = start[keep], width[keep], depth[keep]
    if len(start) == 0:
        return np.zeros_like(x)
    # samples strictly inside a gap are at its bottom; its two edges stay on the surface
    k = np.clip(np.searchsorted(start + 1e-9, x) - 1, 0, None)
    inside = (x > start[k] + 1e-9) & (x < start[k] + width[k] - 1e-9)
    return np.where(inside, -depth[k], 0.0)


def _mixed(rng: np.random.Generator, x: np.ndarray,
           cfg: MixedConfig) -> tuple[np.ndarray, Segments]:
    dx = x[1] - x[0]
    z = np.empty_like(x)
    segments = []
    start = 0
    while start < len(x):
        length = _snap(rng.uniform(*cfg.segment_length), dx)
        stop = min(len(x), start + int(round(length / dx)) + 1)
        if len(x) - stop < 2:  # a last piece too short to be a terrain joins this one
            stop = len(x)
        spec = terrain_spec(cfg.terrains[rng.integers(len(cfg.terrains))])
        piece = split_segments(spec.generate(rng, x[start:stop], _default_config(spec.config)))[0]
        base = z[start - 1] if start > 0 else 0.0
        z[start:stop] = base + piece
        segments.append((float(x[start]), spec.name))
        start = stop
    return z, tuple(segments)


@functools.cache
def _default_config(config: type) -> object:
    return config()


# --- difficulty levels (the terrain curriculum) ----------------------------------------------


def _scaled(r: Range, level: float) -> Range:
    return (r[0] * level, r[1] * level)


def _incline_at(cfg: InclineConfig, level: float) -> InclineConfig:
    return dataclasses.replace(cfg, angle_deg=_scaled(cfg.angle_deg, level))


def _steps_at(cfg: StepsConfig, level: float) -> StepsConfig:
    return dataclasses.replace(cfg, step_height=_scaled(cfg.step_height, level))


def _slopes_at(cfg: SlopesConfig, level: float) -> SlopesConfig:
    return dataclasses.replace(cfg, slope_change_deg=_scaled(cfg.slope_change_deg, level),
                               max_slope_deg=cfg.max_slope_deg * level)


def _gaps_at(cfg: GapsConfig, level: float) -> GapsConfig:
    # the depth, not the width: a narrow deep slot catches a toe as surely as a wide gap
    # (a width curriculum never left level 0.28, docs/DECISIONS.md), a shallow one only trips
    return dataclasses.replace(cfg, depth=_scaled(cfg.depth, level))


def _incline_span(cfg: InclineConfig, run: float) -> Range:
    rise = math.tan(math.radians(cfg.angle_deg[1])) * run
    return (-rise if cfg.downhill_probability > 0 else 0.0,
            rise if cfg.downhill_probability < 1 else 0.0)

for _name, _gen, _cfg, _at in (
    ("flat", _flat, FlatConfig, None),
    ("incline", _incline, InclineConfig, _incline_at),
    ("steps", _steps, StepsConfig, _steps_at),
    ("slopes", _slopes, SlopesConfig, _slopes_at),
    ("gaps", _gaps, GapsConfig, _gaps_at),
    ("mixed", _mixed, MixedConfig, None),
):
    register_terrain(_name, _gen, _cfg, _at, _incline_span if _name == "incline" else None)

#: The paper's terrains, in the order PLAiD learns them, then the zero-shot one.
PAPER_TERRAINS: tuple[str, ...] = ("flat", "incline", "steps", "slopes", "gaps", "mixed")
