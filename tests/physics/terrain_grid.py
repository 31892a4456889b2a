"""The terrain tests' grid: the default one, and where its flat start lies."""

import numpy as np

from plaid.physics.terrain import TerrainGrid

GRID = TerrainGrid()
DX = GRID.dx


def start_index(grid: TerrainGrid = GRID) -> int:
    """Index of the first sample at ``flat_start``."""
    i = int(np.argmin(np.abs(grid.x - grid.flat_start)))
    assert abs(grid.x[i] - grid.flat_start) < 1e-9
    return i
