"""Terrain height profiles: pure generators, a registry, and sampling.

A terrain is a height profile ``z(x)`` sampled on a regular grid (:class:`TerrainGrid`). Every
generator is a pure function ``(rng, x, config) -> z`` over the grid points past the flat start;
the same generator and seed give the same terrain. The defaults are the paper's ranges
(section 8.5); every range is a field of the terrain's config dataclass.

Register your own terrain with :func:`register_terrain` (or the ``plaid.terrains`` entry point)
and it becomes a task name everywhere in plaid.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

Range = tuple[float, float]


@dataclass(frozen=True)
class TerrainGrid:
    """Where terrain heights are sampled, and the height field's elevation range."""

    dx: float = 0.025
    """Spacing of the height samples (m); 2.5 cm resolves 25 cm gaps and sharp steps."""
    behind: float = 5.0
    """Length of flat ground behind the start (m)."""
    length: float = 160.0
    """Length ahead of the start (m): 100 s at 1.5 m/s plus the 3 m look-ahead and a margin."""
    flat_start: float = 2.0
    """Flat ground ahead of the start before a terrain's features begin (m)."""
    z_min: float = -40.0
    """Lowest height the height field can hold (m)."""
    z_max: float = 110.0
    """Highest height the height field can hold (m); a 25 deg incline over 158 m rises 74 m."""

    def __post_init__(self) -> None:
        _check(self.dx > 0, "TerrainGrid.dx", self.dx, "> 0")
        _check(self.behind >= 0, "TerrainGrid.behind", self.behind, ">= 0")
        _check(self.length > 0, "TerrainGrid.length", self.length, "> 0")
        _check(0 <= self.flat_start < self.length, "TerrainGrid.flat_start", self.flat_start,
               f"in [0, length={self.length})")
        _check(self.z_min < 0 < self.z_max, "TerrainGrid.z_min/z_max", (self.z_min, self.z_max),
               "z_min < 0 < z_max")

    @property
    def num_points(self) -> int:
        return int(round((self.behind + self.length) / self.dx)) + 1

    @property
    def x_min(self) -> float:
        return -self.behind

    @property
    def x(self) -> np.ndarray:
        """The sample positions (m), from ``-behind`` to ``length``."""
        return self.x_min + self.dx * np.arange(self.num_points)


@dataclass(frozen=True)
class TerrainProfile:
    """A terrain: heights (m) at the grid's sample positions."""

    grid: TerrainGrid
    heights: np.ndarray
    kind: str = "flat"

    @classmethod
    def flat(cls, grid: TerrainGrid) -> "TerrainProfile":
        return cls(grid, np.zeros(grid.num_points), "flat")

    def height_at(self, x: np.ndarray | float) -> np.ndarray:
        """Heights at positions ``x``, linearly interpolated as MuJoCo's height field is."""
        return np.interp(x, self.grid.x, self.heights)


#: Holes narrower than this (m) are filled in :func:`surface`: more than the widest gap of the
#: paper's terrains (30 cm) and less than the shortest step or slope piece.
SURFACE_WINDOW = 0.5


def surface(heights: np.ndarray, dx: float, window: float = SURFACE_WINDOW) -> np.ndarray:
    """The surface a foot stands on: ``heights`` ``(..., points)`` with every hole narrower than
    ``window`` metres filled to its rim (a morphological closing along the last axis).

    Gaps are filled; flat ground, inclines, steps and the outside of slopes' bends are unchanged.
    A valley between two slopes fills by at most ``window / 2 * tan(slope)`` at its crease (9 cm
    at 20 degrees each side).
    """
    k = max(1, int(round(window / dx))) | 1  # odd, so the window is centred
    pad = k - 1  # both passes' halves: beyond the ends the ground continues level
    z = np.concatenate([np.repeat(heights[..., :1], pad, -1), heights,
                        np.repeat(heights[..., -1:], pad, -1)], axis=-1)
    return _sliding(_sliding(z, k, np.maximum), k, np.minimum)


def _sliding(z: np.ndarray, k: int, op: np.ufunc) -> np.ndarray:
    """``op`` (``np.maximum`` or ``np.minimum``) over every window of ``k`` samples along the
    last axis: ``out[..., i] = op.reduce(z[..., i:i + k])``, the same numbers as the reduction
    (either is exact), in about log2(k) array passes instead of k per sample: windows of 2, 4,
    8, ... samples, then two overlapping windows of the largest power of 2 <= k."""
    span, cur = 1, z
    while 2 * span <= k:  # cur[..., i]: op over z[..., i:i + 2 span]
        cur = op(cur[..., :cur.shape[-1] - span], cur[..., span:])
        span *= 2
    n = z.shape[-1] - k + 1
    return op(cur[..., :n], cur[..., k - span:k - span + n])


def _check(ok: bool, name: str, value: object, allowed: str) -> None:
    if not ok:
        raise ValueError(f"{name} = {value!r} is out of range: it must be {allowed}")


def _check_range(name: str, r: Range, low: float = -math.inf, high: float = math.inf) -> None:
    ok = len(r) == 2 and low <= r[0] <= r[1] <= high
    _check(ok, name, r, f"(min, max) with {low} <= min <= max <= {high}")


# --- the paper's terrains -------------------------------------------------------------------


@dataclass(frozen=True)
class FlatConfig:
    """Flat ground: no parameters, never randomised."""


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

    kinds: tuple[str, ...] = ("flat", "incline", "steps", "slopes", "gaps")
    """The terrains to draw segments from (each with its own default config)."""
    segment_length: Range = (6.0, 10.0)
    """Length of each segment (m)."""

    def __post_init__(self) -> None:
        _check(len(self.kinds) > 0 and "mixed" not in self.kinds, "mixed.kinds", self.kinds,
               "a non-empty list of terrains other than mixed")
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


def _mixed(rng: np.random.Generator, x: np.ndarray, cfg: MixedConfig) -> np.ndarray:
    dx = x[1] - x[0]
    z = np.empty_like(x)
    start = 0
    while start < len(x):
        length = _snap(rng.uniform(*cfg.segment_length), dx)
        stop = min(len(x), start + int(round(length / dx)) + 1)
        if len(x) - stop < 2:  # a last piece too short to be a terrain joins this one
            stop = len(x)
        kind = cfg.kinds[rng.integers(len(cfg.kinds))]
        spec = terrain_spec(kind)
        piece = spec.generate(rng, x[start:stop], _default_config(spec.config))
        base = z[start - 1] if start > 0 else 0.0
        z[start:stop] = base + piece
        start = stop
    return z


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


class Generator(Protocol):
    def __call__(self, rng: np.random.Generator, x: np.ndarray, config: object) -> np.ndarray: ...


class LevelScale(Protocol):
    def __call__(self, config: object, level: float) -> object: ...


@dataclass(frozen=True)
class TerrainSpec:
    """A registered terrain: its generator, its config dataclass, and how the config scales
    with a difficulty level in [0, 1] (``None``: the terrain has no levels)."""

    name: str
    generate: Generator
    config: type = field(default=FlatConfig)
    at_level: LevelScale | None = None
    span: Callable[[object, float], Range] | None = None
    """``span(config, run)``: the lowest and highest height any terrain of this config can reach
    over ``run`` metres of features, if the terrain can bound it (checked against the height
    field's range when an env config is made); ``None``: checked when each terrain is drawn."""


TERRAINS: dict[str, TerrainSpec] = {}


def register_terrain(name: str, generate: Generator, config: type,
                     at_level: LevelScale | None = None,
                     span: Callable[[object, float], Range] | None = None) -> None:
    """Add a terrain to plaid: ``generate(rng, x, config) -> z`` with ``z[0] == 0``.

    ``x`` are the sample positions past the flat start; ``config`` is an instance of the frozen
    dataclass ``config`` (its defaults are the terrain's defaults). ``at_level(config, level)``,
    if given, returns the config of difficulty ``level`` in [0, 1]: level 1 is ``config`` itself
    (the full ranges, used for evaluation), level 0 the gentlest version the terrain curriculum
    starts from (``EnvConfig.curriculum``).
    """
    if not name or not name.replace("_", "").isalnum():
        raise ValueError(f"terrain name must be alphanumeric (underscores allowed), got {name!r}")
    if not dataclasses.is_dataclass(config):
        raise TypeError(f"config for terrain {name!r} must be a dataclass, got {config!r}")
    if at_level is not None and not callable(at_level):
        raise TypeError(f"at_level for terrain {name!r} must be callable, got {at_level!r}")
    TERRAINS[name] = TerrainSpec(name, generate, config, at_level, span)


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


def _load_entry_points() -> None:
    from importlib.metadata import entry_points

    for ep in entry_points(group="plaid.terrains"):
        if ep.name not in TERRAINS:
            # (generator, config) or (generator, config, at_level)
            register_terrain(ep.name, *ep.load())


def terrain_names() -> tuple[str, ...]:
    """Every terrain: the built-in ones, those registered, and those of installed packages'
    ``plaid.terrains`` entry points."""
    _load_entry_points()
    return tuple(TERRAINS)


def terrain_spec(name: str) -> TerrainSpec:
    """The registered terrain called ``name``, or a clear error listing the known ones."""
    if name not in TERRAINS:
        _load_entry_points()
    if name not in TERRAINS:
        raise ValueError(f"unknown terrain {name!r}; the terrains are {', '.join(TERRAINS)}")
    return TERRAINS[name]


def make_config(name: str, overrides: dict | None = None) -> object:
    """The config of terrain ``name`` with ``overrides`` (a dict of field -> value) applied."""
    spec = terrain_spec(name)
    overrides = dict(overrides or {})
    fields = {f.name: f for f in dataclasses.fields(spec.config)}
    for key, value in overrides.items():
        if key not in fields:
            raise ValueError(
                f"unknown field {key!r} for terrain {name!r}; its fields are "
                f"{', '.join(fields) or '(none)'}"
            )
        if isinstance(value, list):
            overrides[key] = tuple(value)
    return spec.config(**overrides)


def config_at_level(name: str, config: object, level: float) -> object:
    """``config`` of terrain ``name`` at difficulty ``level`` in [0, 1]; a terrain without
    levels, or level 1, gives ``config`` unchanged."""
    if not 0.0 <= level <= 1.0:
        raise ValueError(f"level must be in [0, 1], got {level!r}")
    spec = terrain_spec(name)
    if spec.at_level is None or level == 1.0:
        return config
    return spec.at_level(config, level)


def check_fits(name: str, config: object, grid: TerrainGrid) -> None:
    """Raise if terrain ``name`` with ``config`` can leave ``grid``'s height range (for the
    terrains that bound their heights, ``TerrainSpec.span``), naming the fields to change."""
    spec = terrain_spec(name)
    if spec.span is None:
        return
    low, high = spec.span(config, grid.length - grid.flat_start)
    if low < grid.z_min or high > grid.z_max:
        raise ValueError(
            f"terrain {name!r} with {config} can span heights [{low:.2f}, {high:.2f}] m, outside "
            f"the height field's [z_min={grid.z_min}, z_max={grid.z_max}]; widen grid.z_min/"
            f"z_max, shorten grid.length or change terrain_params")


def has_levels(name: str) -> bool:
    """Whether terrain ``name`` declares how its config scales with a difficulty level."""
    return terrain_spec(name).at_level is not None


def generate(
    name: str,
    rng: np.random.Generator,
    grid: TerrainGrid = TerrainGrid(),
    config: object | None = None,
) -> TerrainProfile:
    """A new terrain of kind ``name``: flat behind and up to ``grid.flat_start``, then features."""
    spec = terrain_spec(name)
    if config is None:
        config = spec.config()
    elif not isinstance(config, spec.config):
        raise TypeError(f"config for terrain {name!r} must be a {spec.config.__name__}, "
                        f"got {type(config).__name__}")
    x = grid.x
    start = int(np.searchsorted(x, grid.flat_start - 1e-9))
    heights = np.zeros(grid.num_points)
    heights[start:] = spec.generate(rng, x[start:], config)
    low, high = heights.min(), heights.max()
    if low < grid.z_min or high > grid.z_max:
        raise ValueError(
            f"terrain {name!r} spans heights [{low:.2f}, {high:.2f}] m, outside the height "
            f"field's [z_min={grid.z_min}, z_max={grid.z_max}]; widen TerrainGrid.z_min/z_max "
            f"or shorten TerrainGrid.length"
        )
    return TerrainProfile(grid, heights, name)
