"""Progress rules of the task: the stall and sink terminations and the terrain curriculum.

They exist so that standing or marking time is never a local optimum of training, and so that
a fall is charged to the step that caused it:

* **stall termination**: every ``stall_seconds`` of an episode the root must have advanced at
  least ``stall_distance`` metres since the last check, or the episode ends as a fall (terminated,
  reward 0 from then on);
* **sink termination**: a foot below the terrain's surface (the ground with its gaps filled)
  by more than ``sink_depth`` ends the episode as a fall at once. Without it a foot that drops
  into a gap ends the episode only when the body hits the bottom, 40-53 actions later
  (measured). On gaps it did not help (docs/DECISIONS.md, "Gaps"), so it is off in the presets;
* **terrain curriculum** (after legged_gym's terrain levels): each env has a difficulty level in
  [0, 1] that scales its terrain's ranges (``plaid.physics.terrain.config_at_level``: incline
  angle, step height, gap width, slope changes). When an episode ends the level moves up a step
  if the biped crossed its terrain (no fall, and at least ``up_fraction`` of the distance the
  target speed covers in the episode's time), and down a step if it fell or stalled, or walked
  less than ``down_fraction`` of that distance.

Each is a field of ``env.training`` (:mod:`plaid.task.shaping`). Evaluation and scoring never
use any of them: they run the full ranges, and a stall there is
no fall (``plaid.train.evaluate``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plaid.task.observations import sample_heights


@dataclass(frozen=True)
class CurriculumConfig:
    """The terrain difficulty curriculum; off by default."""

    enabled: bool = False
    """Give each env a difficulty level that follows its progress (terrains without levels,
    such as flat and mixed, ignore it)."""
    start: float = 0.0
    """Level every env starts at, in [0, 1]."""
    step: float = 0.1
    """Change of the level after an episode that crossed (up) or failed (down)."""
    up_fraction: float = 0.5
    """An episode crossed its terrain when it did not fall and covered at least this fraction of
    target_speed x its duration. At 0.8 the incline's levels stopped at 0.75 (15-19 degrees):
    the biped climbs slower than 0.8 m/s there (docs/DECISIONS.md)."""
    down_fraction: float = 0.25
    """An episode failed when it fell or stalled, or covered less than this fraction."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.start <= 1.0:
            raise ValueError(f"curriculum.start must be in [0, 1], got {self.start!r}")
        if not 0.0 < self.step <= 1.0:
            raise ValueError(f"curriculum.step must be in (0, 1], got {self.step!r}")
        if not 0.0 <= self.down_fraction <= self.up_fraction:
            raise ValueError(f"curriculum fractions must satisfy 0 <= down_fraction <= "
                             f"up_fraction, got down_fraction={self.down_fraction!r}, "
                             f"up_fraction={self.up_fraction!r}")


def next_levels(config: CurriculumConfig, levels: np.ndarray, failed: np.ndarray,
                distance: np.ndarray, seconds: np.ndarray, target_speed: float) -> np.ndarray:
    """The levels after episodes that ended: ``failed`` (fell, stalled or a physics failure),
    ``distance`` walked (m) in ``seconds``."""
    expected = target_speed * seconds
    up = ~failed & (distance >= config.up_fraction * expected)
    down = failed | (distance < config.down_fraction * expected)
    moved = levels + config.step * (up.astype(float) - (down & ~up).astype(float))
    return np.clip(moved, 0.0, 1.0)


def stalled(x: np.ndarray, window_start_x: np.ndarray, steps: np.ndarray,
            window_steps: int, min_distance: float) -> np.ndarray:
    """Envs whose root advanced less than ``min_distance`` in the window that ends at this step
    (windows end every ``window_steps`` steps of an episode); ``window_steps`` 0: never."""
    if window_steps <= 0:
        return np.zeros(len(x), dtype=bool)
    check = (steps > 0) & (steps % window_steps == 0)
    return check & (x - window_start_x < min_distance)


def sunk(feet: np.ndarray, surface: np.ndarray, x_min: float, dx: float,
         depth: float) -> np.ndarray:
    """Envs with a foot more than ``depth`` metres below the surface under it: ``feet`` ``(n,
    k, 2)`` are (x, z) of each env's feet, ``surface`` ``(n, points)`` the surface heights on the
    grid ``x_min + dx * i``; ``depth`` 0: never."""
    if depth <= 0:
        return np.zeros(len(feet), dtype=bool)
    ground = sample_heights(surface, slice(None), x_min, dx, feet[..., 0])
    return (feet[..., 1] < ground - depth).any(axis=1)
