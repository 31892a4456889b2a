"""What a vector env holds per env about its terrain, and its writing into the env's model.

Env i has a terrain, a profile (its heights, and the surface that the sink rule and
foothold shaping read), a difficulty level (the terrain curriculum, ``plaid.task.levels``) and
its own seeded generator, from which it draws its terrains and its episodes' start phases. A
new terrain is written into env i's own ``MjModel``: its height field, or the ground boxes
along it near the biped (``ground: boxes``, ``plaid.physics.ground``).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from plaid.envs.config import EnvConfig
from plaid.physics import terrain as terrains
from plaid.physics.batch import BatchPhysics
from plaid.physics.biped import write_terrain
from plaid.physics.ground import BoxGrounds, pieces_needed, polyline
from plaid.physics.terrain import TerrainProfile
from plaid.task import observations as obs_layout
from plaid.task.levels import next_levels


BOX_SAMPLES = 8
"""Terrains drawn of each kind, at full difficulty, to size a model's ground boxes."""
BOX_ROOM = 1.25
"""Boxes a model gets per piece of the densest sampled window, where ``env.ground_boxes`` is
too few."""


def ground_boxes(config: EnvConfig, names: Sequence[str]) -> int:
    """The ground boxes for a batch of the terrains ``names``: ``env.ground_boxes``, or, where
    a terrain has more pieces within a window than that (a registered terrain of smooth bumps
    bends at every sample), :data:`BOX_ROOM` times the most of :data:`BOX_SAMPLES` terrains of
    each kind, drawn at full difficulty from a generator of their own (no env's draws change).
    Terrains that fit keep ``env.ground_boxes``: the same model and the same numbers. Another
    ``env.ground`` than ``boxes`` has no boxes to size: ``env.ground_boxes`` as it is."""
    if config.ground != "boxes":
        return config.ground_boxes
    grid, need = config.grid, 0
    for name in sorted(set(names) - {"flat"}):
        cfg = terrains.config_at_level(name, config.terrain_config(name), 1.0)
        rng = np.random.default_rng(0)
        for _ in range(BOX_SAMPLES):
            px, _ = polyline(grid.x, terrains.generate(name, rng, grid, cfg).heights)
            need = max(need, pieces_needed(px))
    return config.ground_boxes if need <= config.ground_boxes else int(np.ceil(BOX_ROOM * need))


class TerrainBank:
    """The terrains of ``physics``' envs: env i's terrain is ``terrains[i]``, its generator the child
    ``seed_keys[i]`` of a seed (:meth:`seed`). Every env starts on flat ground at the start
    level; :meth:`draw` gives envs their episodes' terrains."""

    def __init__(self, config: EnvConfig, terrains: Sequence[str], physics: BatchPhysics,
                 seed_keys: Sequence[int]):
        grid = config.grid
        num_envs = len(terrains)
        self.config = config
        self.terrains = tuple(terrains)
        self.physics = physics
        self._configs = {k: config.terrain_config(k) for k in set(self.terrains)}
        self._seed_keys = tuple(seed_keys)
        """Env i draws from ``SeedSequence(seed).spawn(...)``'s child ``seed_keys[i]``: envs
        with the same key and seed get the same terrains and starts in any batch."""
        self.boxes = BoxGrounds(physics.models, park_z=grid.z_min - 10.0) \
            if config.ground == "boxes" else None
        """The ground boxes, laid along each env's terrain near its biped (``ground: boxes``)."""
        self.heights = np.zeros((num_envs, grid.num_points))
        self.surface = np.zeros((num_envs, grid.num_points))  # the sink rule's, foothold's
        self.uses_surface = bool(config.training.sink_depth or config.training.foothold)
        self.profiles: list[TerrainProfile] = [TerrainProfile.flat(grid)] * num_envs
        if self.boxes is not None:
            for i in range(num_envs):
                self.boxes.set_profile(i, grid.x, self.heights[i], 0.0)
            physics.update_models()
        self.levels = np.full(num_envs, self.start_level)
        """Each env's terrain difficulty in [0, 1] (1 when the curriculum is off)."""
        self.rngs: list[np.random.Generator] = []

    @property
    def start_level(self) -> float:
        """A new env's level: the curriculum's start, or 1 (full ranges) without it."""
        curriculum = self.config.training.curriculum
        return curriculum.start if curriculum.enabled else 1.0

    def seed(self, seed: int | None, ids: Sequence[int] | None = None) -> None:
        """Env i's generator (each of ``ids``, default all) from ``SeedSequence(seed)``'s child
        ``seed_keys[i]``."""
        root = np.random.SeedSequence(seed)  # its spawn(n)[k] is the child of spawn key (k,)
        if not self.rngs:
            self.rngs = [None] * len(self.terrains)  # type: ignore[list-item]
        for i in range(len(self.terrains)) if ids is None else ids:
            self.rngs[i] = np.random.default_rng(
                np.random.SeedSequence(root.entropy, spawn_key=(self._seed_keys[i],)))

    def restart(self, seed: int, ids: np.ndarray) -> None:
        """A seeded reset of ``ids``: their generators from ``seed``, their levels back to the
        start."""
        self.seed(seed, ids)
        self.levels[ids] = self.start_level

    def draw(self, ids: np.ndarray) -> None:
        """A new terrain for each env of ``ids`` at its level, from its generator, written into
        its model (flat ground stays as it is: its boxes are laid under the start again)."""
        grid = self.config.grid
        changed = False
        for i in ids:
            name = self.terrains[i]
            if name != "flat" or self.profiles[i].terrain != "flat":
                cfg = terrains.config_at_level(name, self._configs[name], float(self.levels[i]))
                profile = terrains.generate(name, self.rngs[i], grid, cfg)
                self.write(i, profile)
                self.profiles[i] = profile
                self.heights[i] = profile.heights
                if self.uses_surface:
                    self.surface[i] = terrains.surface(profile.heights, grid.dx)
                changed = True
            elif self.boxes is not None:  # the same flat ground, under the start again
                self.boxes.lay(int(i), 0.0)
                changed = True
        if changed:
            self.physics.update_models()

    def write(self, i: int, profile: TerrainProfile, x: float = 0.0) -> None:
        """Env ``i``'s ground becomes ``profile`` (its boxes laid around ``x``); the caller
        hands the batch its models again."""
        if self.boxes is None:
            write_terrain(self.physics.models[i], profile)
        else:
            self.boxes.set_profile(i, profile.grid.x, profile.heights, x)

    def follow(self, x: np.ndarray) -> None:
        """Lay the ground boxes again where a biped (root at ``x``) nears their end."""
        if self.boxes is not None and self.boxes.follow(x):
            self.physics.update_models()

    def terrains_under(self, x: np.ndarray) -> list[str]:
        """The terrain under ``x`` in each env: the piece's of a terrain of pieces (``mixed``,
        :meth:`TerrainProfile.terrain_at`), else the env's own terrain."""
        return [p.terrain_at(float(xi)) for p, xi in zip(self.profiles, x)]

    def ground(self, ids: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The terrain's height under ``x`` in each env of ``ids``."""
        grid = self.config.grid
        return obs_layout.sample_heights(self.heights, ids, grid.x_min, grid.dx,
                                         np.asarray(x)[:, None])[:, 0]

    def next_levels(self, done: np.ndarray, failed: np.ndarray, distance: np.ndarray,
                    seconds: np.ndarray) -> None:
        """The next episode's level of each env whose episode is ``done`` (with the
        curriculum): up or down by the outcome (``failed``, ``distance`` walked in
        ``seconds``)."""
        if not self.config.training.curriculum.enabled:
            return
        ids = np.flatnonzero(done)
        self.levels[ids] = next_levels(self.config.training.curriculum, self.levels[ids],
                                       failed[ids], distance[ids], seconds[ids],
                                       self.config.reward.target_speed)

    def check_state(self, state: dict[str, Any]) -> None:
        """Raise if ``state`` (:meth:`set_state`'s) holds terrains of another grid."""
        heights = state["heights"].numpy()
        if heights.shape != self.heights.shape:
            raise ValueError(f"env state has terrains of {heights.shape[1]} points, this env's "
                             f"grid has {self.heights.shape[1]}")

    def get_state(self) -> dict[str, Any]:
        """The terrains, levels and generators (plain tensors, strings and lists), for
        ``BipedVectorEnv.get_state``."""
        import torch

        return {
            "levels": torch.from_numpy(self.levels.copy()),
            "heights": torch.from_numpy(self.heights.copy()),
            "profile_terrains": [p.terrain for p in self.profiles],
            "profile_segments": [[[x, name] for x, name in p.segments] for p in self.profiles],
            "rngs": [r.bit_generator.state for r in self.rngs],
            **({"ground_centres": torch.from_numpy(self.boxes.centres.copy())}
               if self.boxes is not None else {}),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore the terrains, levels and generators of an env state (tensors of
        ``BipedVectorEnv.get_state``, its physics already restored), and hand the batch its
        models again."""
        grid = self.config.grid
        # boxes around where they were laid (a state without them: around each root)
        centres = state["ground_centres"].numpy() if state.get("ground_centres") is not None \
            else self.physics.root_x().copy()
        heights = state["heights"].numpy()
        self.heights[:] = heights
        if self.uses_surface:
            self.surface[:] = terrains.surface(heights, grid.dx)
        segments = state.get("profile_segments") or [()] * len(self.profiles)
        for i, name in enumerate(state["profile_terrains"]):
            self.profiles[i] = TerrainProfile(grid, self.heights[i].copy(), name,
                                              tuple((float(x), str(k)) for x, k in segments[i]))
            self.write(i, self.profiles[i], float(centres[i]))
        self.physics.update_models()
        self.levels[:] = state["levels"].numpy()
        for rng, rng_state in zip(self.rngs, state["rngs"]):
            rng.bit_generator.state = rng_state
