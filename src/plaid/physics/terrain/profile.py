"""Where terrain heights are sampled and what a terrain is: :class:`TerrainGrid`,
:class:`TerrainProfile`, the surface a foot stands on (:func:`surface`), and the range checks
the terrains' configs share."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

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
    terrain: str = "flat"
    """The registered terrain that generated it (``plaid.physics.terrain``)."""
    segments: tuple[tuple[float, str], ...] = ()
    """A terrain made of other terrains' pieces (``mixed``): ``(start x, terrain)`` of each
    piece, in order; empty for a terrain of one kind."""

    @classmethod
    def flat(cls, grid: TerrainGrid) -> "TerrainProfile":
        return cls(grid, np.zeros(grid.num_points), "flat")

    def height_at(self, x: np.ndarray | float) -> np.ndarray:
        """Heights at positions ``x``, linearly interpolated as MuJoCo's height field is."""
        return np.interp(x, self.grid.x, self.heights)

    def terrain_at(self, x: float) -> str:
        """The terrain of the piece under ``x``: the last segment that starts at or before it
        (the first segment before the first starts, on the flat start), or :attr:`terrain`
        itself when it has no segments."""
        if not self.segments:
            return self.terrain
        k = int(np.searchsorted([s for s, _ in self.segments], x, side="right")) - 1
        return self.segments[max(k, 0)][1]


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
    ok = (isinstance(r, (list, tuple)) and len(r) == 2
          and all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
                  for v in r)
          and low <= r[0] <= r[1] <= high)
    _check(ok, name, r, f"(min, max) of finite numbers with {low} <= min <= max <= {high}")
