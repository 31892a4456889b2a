"""The terrain registry: :class:`TerrainSpec`, :func:`register_terrain` and the functions that
look terrains up, make their configs, scale them to a level and draw them.

Importing :mod:`plaid.physics.terrain` (which any import of this module does first) registers
the built-in terrains (:mod:`plaid.physics.terrain.builtin`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from plaid.compat import move_fields
from plaid.physics.terrain.profile import Range, TerrainGrid, TerrainProfile


@dataclass(frozen=True)
class FlatConfig:
    """Flat ground: no parameters, never randomised."""


Segments = tuple[tuple[float, str], ...]
"""``(start x, terrain)`` of each piece of a terrain made of other terrains' pieces."""


class Generator(Protocol):
    def __call__(self, rng: np.random.Generator, x: np.ndarray,
                 config: object) -> np.ndarray | tuple[np.ndarray, Segments]: ...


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
    """Add a terrain to plaid: ``generate(rng, x, config) -> z`` with ``z[0] == 0`` (or
    ``(z, segments)`` for a terrain made of other terrains' pieces, as ``mixed`` is: see
    :attr:`TerrainProfile.segments`).

    ``x`` are the sample positions past the flat start; ``config`` is an instance of the frozen
    dataclass ``config`` (its defaults are the terrain's defaults). ``at_level(config, level)``,
    if given, returns the config of difficulty ``level`` in [0, 1]: level 1 is ``config`` itself
    (the full ranges, used for evaluation), level 0 the gentlest version the terrain curriculum
    starts from (``EnvConfig.training.curriculum``).
    """
    if not name or not name.replace("_", "").isalnum():
        raise ValueError(f"terrain name must be alphanumeric (underscores allowed), got {name!r}")
    if not dataclasses.is_dataclass(config):
        raise TypeError(f"config for terrain {name!r} must be a dataclass, got {config!r}")
    if at_level is not None and not callable(at_level):
        raise TypeError(f"at_level for terrain {name!r} must be callable, got {at_level!r}")
    TERRAINS[name] = TerrainSpec(name, generate, config, at_level, span)


def _load_entry_points() -> None:
    from importlib.metadata import entry_points

    for ep in entry_points(group="plaid.terrains"):
        if ep.name not in TERRAINS:
            # (generator, config[, at_level[, span]]): register_terrain's arguments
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
    moved = getattr(spec.config, "moved_fields", None)
    overrides = move_fields(dict(overrides or {}), moved, name) if moved else dict(overrides or {})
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
    """A new terrain ``name``: flat behind and up to ``grid.flat_start``, then features."""
    spec = terrain_spec(name)
    if config is None:
        config = spec.config()
    elif not isinstance(config, spec.config):
        raise TypeError(f"config for terrain {name!r} must be a {spec.config.__name__}, "
                        f"got {type(config).__name__}")
    x = grid.x
    start = int(np.searchsorted(x, grid.flat_start - 1e-9))
    heights = np.zeros(grid.num_points)
    heights[start:], segments = split_segments(spec.generate(rng, x[start:], config))
    low, high = heights.min(), heights.max()
    if low < grid.z_min or high > grid.z_max:
        raise ValueError(
            f"terrain {name!r} spans heights [{low:.2f}, {high:.2f}] m, outside the height "
            f"field's [z_min={grid.z_min}, z_max={grid.z_max}]; widen TerrainGrid.z_min/z_max "
            f"or shorten TerrainGrid.length"
        )
    return TerrainProfile(grid, heights, name, segments)


def split_segments(out: np.ndarray | tuple[np.ndarray, Segments]
                   ) -> tuple[np.ndarray, Segments]:
    """A generator's heights and segments (none for a terrain of one kind)."""
    if isinstance(out, tuple):
        z, segments = out
        return z, tuple((float(x), str(name)) for x, name in segments)
    return out, ()
