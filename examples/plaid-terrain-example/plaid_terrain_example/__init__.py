"""Rubble: a terrain for plaid from outside plaid.

Flat ground strewn with low bumps (and a few dips), each a smooth raised-cosine hump of its own
height and length, with flat ground of random length between two of them. plaid finds it through
this package's ``plaid.terrains`` entry point (``rubble = "plaid_terrain_example:RUBBLE"``) and
it becomes a task name everywhere: ``plaid render --task rubble``, ``plaid train --task rubble``,
``plaid add-skill DIR --task rubble``.

What plaid asks of a terrain (``plaid.physics.terrain.register_terrain``):

* a generator ``generate(rng, x, config) -> z``: ``x`` are the sample positions (m, a regular
  grid of spacing ``x[1] - x[0]``) past the flat start, ``z`` the heights (m) at them, with
  ``z[0] == 0`` so that the ground is continuous where the features begin. It must be a pure
  function of ``rng`` (a ``numpy.random.Generator``, the env's, seeded), ``x`` and ``config``:
  the same seed gives the same terrain;
* a frozen dataclass of the terrain's parameters, whose defaults are the terrain's defaults
  (``env.terrain_params`` and ``env.training.terrains`` override its fields by name);
* optionally ``at_level(config, level)``: the config at a difficulty level in [0, 1] for the
  terrain curriculum (``env.training.curriculum``), level 1 being ``config`` itself;
* optionally ``span(config, run)``: the lowest and highest height the terrain can reach over
  ``run`` metres, checked against the height field's range when an env config is made.

Everything is defined at the top level of this module, so that worker processes, which import
plaid afresh and load the entry point themselves, get the same terrain.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RUBBLE", "RubbleConfig", "rubble", "rubble_at_level", "rubble_span"]

Range = tuple[float, float]
"""(min, max), drawn uniformly: the same convention as plaid's own terrains."""


def _check_range(name: str, value: Range, low: float, high: float) -> None:
    if not (len(value) == 2 and low <= value[0] <= value[1] <= high):
        raise ValueError(f"rubble.{name} = {value!r} is out of range: it must be (min, max) "
                         f"with {low} <= min <= max <= {high}")


@dataclass(frozen=True)
class RubbleConfig:
    """Low bumps and dips on flat ground; every length and height in metres."""

    bump_height: Range = (0.02, 0.06)
    """Height of each bump (or depth of each dip) at its middle, drawn per bump; within
    [0, 0.3]. The paper's steps are 5-15 cm high; these are lower, but come every metre or so
    and are never level under a foot."""
    bump_length: Range = (0.2, 0.6)
    """Length of each bump along the ground, drawn per bump; within [0.05, 5]. Shorter than the
    biped's foot (0.26 m, its heel and toe spheres 0.2 m apart) is a ridge a sole rocks on,
    longer a gentle swell."""
    spacing: Range = (0.2, 1.0)
    """Flat ground before each bump, drawn per bump; within [0, 20]. The walk's step is about
    0.55 m long."""
    dip_probability: float = 0.25
    """Probability that a bump is a dip (a hollow as deep as a bump is high) instead; in
    [0, 1]."""

    def __post_init__(self) -> None:
        _check_range("bump_height", self.bump_height, 0.0, 0.3)
        _check_range("bump_length", self.bump_length, 0.05, 5.0)
        _check_range("spacing", self.spacing, 0.0, 20.0)
        if not 0.0 <= self.dip_probability <= 1.0:
            raise ValueError(f"rubble.dip_probability = {self.dip_probability!r} is out of "
                             f"range: it must be in [0, 1]")


def rubble(rng: np.random.Generator, x: np.ndarray, config: RubbleConfig) -> np.ndarray:
    """Heights (m) of rubble at the positions ``x`` (past the flat start), with ``z[0] == 0``.

    Bumps are drawn in one batch (enough of them to cover ``x`` at the shortest spacing and
    length), each a raised cosine ``h * (1 - cos(2 pi s)) / 2`` over its length (``s`` from 0 to
    1): zero height and zero slope at both ends, so the ground stays continuous and smooth, and
    flat between bumps. The first bump begins one drawn spacing past ``x[0]``.
    """
    run = float(x[-1] - x[0])
    pitch = config.spacing[0] + config.bump_length[0]  # >= 0.05: bump_length's lower bound
    count = int(run / pitch) + 2
    gaps = rng.uniform(*config.spacing, size=count)
    lengths = rng.uniform(*config.bump_length, size=count)
    heights = rng.uniform(*config.bump_height, size=count)
    signs = np.where(rng.uniform(size=count) < config.dip_probability, -1.0, 1.0)
    starts = x[0] + np.cumsum(gaps) + np.cumsum(lengths) - lengths
    # the bump at or before each sample, and how far along it the sample is (0..1)
    k = np.clip(np.searchsorted(starts, x, side="right") - 1, 0, None)
    s = (x - starts[k]) / lengths[k]
    inside = (s > 0.0) & (s < 1.0)
    z = np.where(inside, signs[k] * heights[k] * 0.5 * (1.0 - np.cos(2.0 * math.pi * s)), 0.0)
    return z


def rubble_at_level(config: RubbleConfig, level: float) -> RubbleConfig:
    """Rubble at difficulty ``level`` in [0, 1]: the bumps' heights scale with the level (level
    0 is flat ground, level 1 the config itself); their lengths and spacing stay, as plaid's
    steps keep their segment lengths."""
    low, high = config.bump_height
    return dataclasses.replace(config, bump_height=(low * level, high * level))


def rubble_span(config: RubbleConfig, run: float) -> Range:
    """The lowest and highest height rubble can reach over any ``run`` metres: one bump's (the
    ground returns to 0 between bumps), below 0 only when dips can be drawn."""
    top = config.bump_height[1]
    return (-top if config.dip_probability > 0 else 0.0,
            top if config.dip_probability < 1 else 0.0)


RUBBLE = (rubble, RubbleConfig, rubble_at_level, rubble_span)
"""The entry point's value: plaid calls ``register_terrain("rubble", *RUBBLE)``."""
