"""What a policy sees: the character state, then the terrain ahead.

The observation is one flat float32 vector of 104 numbers (the layout of the authors' code):

======================  =========  =========================================================
slice                   size       content
======================  =========  =========================================================
``[0:1]``               1          root height above the ground under the root (m)
``[1:25]``              24         (x, z) of each of the 12 bodies relative to the root (m)
``[25:49]``             24         (vx, vz) of each of the 12 bodies, world frame (m/s)
``[49:50]``             1          clip phase in [0, 1)
``[50:54]``             4          clip phase as a one-hot over four quarter-cycle bins
``[54:104]``            50         terrain heights from 0.5 m behind to 3.0 m ahead of the
                                   root, relative to the ground under the root (m)
======================  =========  =========================================================

Bodies are in :data:`plaid.physics.biped.BODIES` order. A blind policy reads ``[:54]``
(:data:`CHARACTER`), a sighted one all of it. The character moves in the x-z plane, so the
heading frame is the world frame.
"""

from __future__ import annotations

import numpy as np

from plaid.physics.biped import NUM_BODIES

PHASE_BINS = 4
TERRAIN_SAMPLES = 50
TERRAIN_BEHIND = 0.5
TERRAIN_AHEAD = 3.0

ROOT_HEIGHT = slice(0, 1)
BODY_POSITIONS = slice(1, 1 + 2 * NUM_BODIES)
BODY_VELOCITIES = slice(BODY_POSITIONS.stop, BODY_POSITIONS.stop + 2 * NUM_BODIES)
PHASE = slice(BODY_VELOCITIES.stop, BODY_VELOCITIES.stop + 1)
PHASE_ONE_HOT = slice(PHASE.stop, PHASE.stop + PHASE_BINS)
CHARACTER = slice(0, PHASE_ONE_HOT.stop)
TERRAIN = slice(CHARACTER.stop, CHARACTER.stop + TERRAIN_SAMPLES)
OBS_SIZE = TERRAIN.stop
CHARACTER_SIZE = CHARACTER.stop

#: Offsets (m) of the terrain samples from the root, from behind to ahead.
TERRAIN_OFFSETS = np.linspace(-TERRAIN_BEHIND, TERRAIN_AHEAD, TERRAIN_SAMPLES)


def sample_heights(heights: np.ndarray, rows: np.ndarray | slice, x_min: float, dx: float,
                   x: np.ndarray) -> np.ndarray:
    """Linearly interpolated terrain heights of ``heights[rows]`` at ``x`` ``(n, k)``.

    ``heights`` is ``(envs, points)`` on the grid ``x_min + dx * i``; positions outside the grid
    take the height of its nearest end. The rows are gathered, never copied whole.
    """
    last = heights.shape[1] - 1
    pos = np.clip((x - x_min) / dx, 0.0, last)
    i0 = np.minimum(pos.astype(np.intp), last - 1)
    w = pos - i0
    r = np.arange(heights.shape[0])[rows][:, None]
    return heights[r, i0] * (1.0 - w) + heights[r, i0 + 1] * w


def observe(
    out: np.ndarray,
    root: np.ndarray,
    body_pos: np.ndarray,
    body_vel: np.ndarray,
    phase: np.ndarray,
    terrain: np.ndarray,
    ground: np.ndarray,
) -> np.ndarray:
    """Fill ``out`` ``(n, 104)`` from the character's state and the terrain samples.

    ``root`` is ``(n, 2)`` (x, z); ``body_pos`` and ``body_vel`` are ``(n, 12, 2)``; ``phase`` is
    ``(n,)`` in cycles; ``terrain`` is ``(n, 50)`` absolute heights at :data:`TERRAIN_OFFSETS`;
    ``ground`` is ``(n,)``, the height under the root.
    """
    n = len(phase)
    out[:, ROOT_HEIGHT] = (root[:, 1] - ground)[:, None]
    out[:, BODY_POSITIONS] = (body_pos - root[:, None, :]).reshape(n, -1)
    out[:, BODY_VELOCITIES] = body_vel.reshape(n, -1)
    frac = np.mod(phase, 1.0)
    out[:, PHASE] = frac[:, None]
    out[:, PHASE_ONE_HOT] = 0.0
    out[np.arange(n), PHASE_ONE_HOT.start + np.minimum((frac * PHASE_BINS).astype(np.intp),
                                                       PHASE_BINS - 1)] = 1.0
    out[:, TERRAIN] = terrain - ground[:, None]
    return out
