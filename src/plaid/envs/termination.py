"""How a vector env's episodes end at a step: terminated on a fall, a physics failure, a stall or
a sink (``plaid.task.levels``'s rules), else truncated at the time limit or near the end of the
terrain. A terminated step earns no reward; a truncated one does."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plaid.envs.config import EnvConfig
from plaid.physics.biped import BODIES
from plaid.task import observations as obs_layout
from plaid.task.levels import stalled, sunk


@dataclass(frozen=True)
class Ends:
    """How each env's step ended, ``(num_envs,)`` booleans."""

    fallen: np.ndarray
    """The biped fell (``BatchPhysics.fallen``; a physics failure may also read as one)."""
    failed: np.ndarray
    """A physics failure (MuJoCo warning, non-finite or too fast state)."""
    stalled: np.ndarray
    """The root advanced too little in the stall window that ended here (no fall)."""
    sunk: np.ndarray
    """A foot sank below the terrain's surface (no fall, no stall)."""
    terminated: np.ndarray
    """Any of the above, in an env still stepped."""
    truncated: np.ndarray
    """Not terminated, at the time limit or near the end of the terrain."""


class Termination:
    """The episode ends of ``config``'s task for ``num_envs`` envs, with the stall rule's
    window start of each (:attr:`stall_x`)."""

    def __init__(self, config: EnvConfig, num_envs: int):
        self.config = config
        self.stall_x = np.zeros(num_envs)
        """Each env's root x where its current stall window began."""
        self._feet = np.array([BODIES.index("right_foot"), BODIES.index("left_foot")])

    def start(self, ids: np.ndarray) -> None:
        """New episodes in envs ``ids``: their first stall window starts at x = 0."""
        self.stall_x[ids] = 0.0

    def decide(self, x: np.ndarray, pos: np.ndarray, steps: np.ndarray, surface: np.ndarray,
               fallen: np.ndarray, failed: np.ndarray, active: np.ndarray) -> Ends:
        """This step's ends: root ``x``, body positions ``pos`` ``(n, bodies, 2)``, ``steps``
        of each episode so far, the terrains' ``surface``, which envs ``fallen`` and ``failed``
        and which were stepped (``active``). A stall window that ends here starts the next."""
        config, training = self.config, self.config.training
        stall = stalled(x, self.stall_x, steps, config.stall_steps,
                        training.stall_distance) & ~fallen & ~failed
        if config.stall_steps:
            window_end = steps % config.stall_steps == 0
            self.stall_x[window_end] = x[window_end]
        grid = config.grid
        sink = sunk(pos[:, self._feet], surface, grid.x_min, grid.dx, training.sink_depth) \
            & ~fallen & ~failed & ~stall
        terminated = (fallen | failed | stall | sink) & active
        end_of_terrain = x > grid.length - obs_layout.TERRAIN_AHEAD - 1.0
        truncated = ~terminated & active & (
            (steps >= config.max_episode_steps) | end_of_terrain
        )
        return Ends(fallen, failed, stall, sink, terminated, truncated)
