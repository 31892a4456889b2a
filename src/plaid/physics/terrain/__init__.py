"""Terrain height profiles: pure generators, a registry, and sampling.

A terrain is a height profile ``z(x)`` sampled on a regular grid (:class:`TerrainGrid`). Every
generator is a pure function ``(rng, x, config) -> z`` over the grid points past the flat start;
the same generator and seed give the same terrain. The defaults are the paper's ranges
(section 8.5); every range is a field of the terrain's config dataclass.

Register your own terrain with :func:`register_terrain` (or the ``plaid.terrains`` entry point)
and it becomes a task name everywhere in plaid.

The names are defined in :mod:`~plaid.physics.terrain.profile` (the grid, profiles and the
surface), :mod:`~plaid.physics.terrain.registry` (the registry and the functions that use it)
and :mod:`~plaid.physics.terrain.builtin` (the paper's terrains, registered on import).
"""

from plaid.physics.terrain.builtin import (
    PAPER_TERRAINS,
    GapsConfig,
    InclineConfig,
    MixedConfig,
    SlopesConfig,
    StepsConfig,
)
from plaid.physics.terrain.profile import (
    SURFACE_WINDOW,
    Range,
    TerrainGrid,
    TerrainProfile,
    surface,
)
from plaid.physics.terrain.registry import (
    TERRAINS,
    FlatConfig,
    Generator,
    LevelScale,
    TerrainSpec,
    check_fits,
    config_at_level,
    generate,
    has_levels,
    make_config,
    register_terrain,
    terrain_names,
    terrain_spec,
)

__all__ = [
    "PAPER_TERRAINS", "SURFACE_WINDOW", "TERRAINS", "FlatConfig", "GapsConfig", "Generator",
    "InclineConfig", "LevelScale", "MixedConfig", "Range", "SlopesConfig", "StepsConfig",
    "TerrainGrid", "TerrainProfile", "TerrainSpec", "check_fits", "config_at_level", "generate",
    "has_levels", "make_config", "register_terrain", "surface", "terrain_names", "terrain_spec",
]
