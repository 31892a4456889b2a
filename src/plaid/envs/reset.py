"""How a vector env's episodes start: which envs a reset starts, each one's start phase, and
reference state initialisation (the clip's pose and velocity at that phase).

A reset leaves the batch nothing to continue from, so the first observation of an episode is
the clip's, from its body kinematics table (:func:`clip_table`): the same numbers as the state's
own kinematics up to the table's interpolation, without a ``Batch.forward`` per reset.
"""

from __future__ import annotations

import functools
from typing import Any, Sequence

import numpy as np

from plaid.motion.reference import GaitConfig, GaitTable, ReferenceGait, clip_body_kinematics
from plaid.physics.batch import BatchPhysics
from plaid.physics.biped import build_model
from plaid.physics.terrain import TerrainGrid


@functools.lru_cache(maxsize=8)
def clip_table(gait: GaitConfig, samples: int = 1024) -> np.ndarray:
    """The clip's body kinematics (``clip_body_kinematics``), computed once per gait."""
    model = build_model(TerrainGrid(length=10.0, flat_start=1.0), substeps=1)  # any terrain
    table = clip_body_kinematics(model, ReferenceGait(gait), samples)
    table.flags.writeable = False
    return table


def clip_bodies(table: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """The clip's bodies at ``phase`` from ``table`` (:func:`clip_table`), ``(n, 12, 4)``: (x,
    z) relative to the root, (vx, vz)."""
    pos = phase * len(table)
    i0 = pos.astype(np.intp) % len(table)
    i1 = (i0 + 1) % len(table)
    w = (pos - np.floor(pos))[:, None, None]
    return table[i0] * (1 - w) + table[i1] * w


def reset_ids(num_envs: int, seed: int | None,
              options: dict[str, Any] | None) -> tuple[np.ndarray, bool]:
    """The envs that ``BipedVectorEnv.reset(seed=seed, options=options)`` starts again, and
    whether that is all of them (no ``reset_mask``); raises on a bad seed or option."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
        raise TypeError(f"seed must be an int or None (one seed for all envs; env i draws "
                        f"from its child seed_keys[i]), got {seed!r}")
    if options is not None and not isinstance(options, dict):
        raise TypeError(f"reset options must be a dict (or None), got {options!r}")
    unknown = sorted(set(options or {}) - {"reset_mask"})
    if unknown:
        raise ValueError(f"reset options {unknown} are not known; the only option is "
                         f"'reset_mask'")
    mask = (options or {}).get("reset_mask")
    if mask is None:
        return np.arange(num_envs), True
    mask = np.asarray(mask)
    if mask.dtype != bool or mask.shape != (num_envs,):
        raise ValueError(f"options['reset_mask'] must be a boolean array of shape "
                         f"({num_envs},), got {mask.dtype} {mask.shape}")
    return np.flatnonzero(mask), False


def start_phases(rngs: Sequence[np.random.Generator], ids: np.ndarray,
                 random: bool) -> np.ndarray:
    """Each env of ``ids``'s start phase: one draw from its generator (``random``), else 0."""
    return np.array([r.uniform() if random else 0.0 for r in (rngs[i] for i in ids)])


class ReferenceStart:
    """Reference state initialisation of a batch's bipeds on ``gait``: the clip's pose and
    velocity at a start phase, standing on the ground under the start, its PD targets the
    clip's pose (clipped to ``ctrl_low``, ``ctrl_high``)."""

    def __init__(self, gait: ReferenceGait, table: GaitTable, ctrl_low: np.ndarray,
                 ctrl_high: np.ndarray):
        self.gait = gait
        self.table = table
        self.clip = clip_table(gait.config)
        """The clip's body positions (end-effector reward) and velocities (first observations)."""
        self._ctrl_low, self._ctrl_high = ctrl_low, ctrl_high

    def bodies(self, phase: np.ndarray) -> np.ndarray:
        """The clip's bodies at ``phase`` (:func:`clip_bodies`)."""
        return clip_bodies(self.clip, phase)

    def apply(self, physics: BatchPhysics, ids: np.ndarray, phase: np.ndarray,
              ground: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Put envs ``ids`` of ``physics`` in the clip's state at ``phase`` over ``ground``
        (the terrain's height under each start) and start their warning counts; returns the
        first observation's body positions and velocities (the clip's, module docstring)."""
        physics.reset(ids)
        angles, velocities, height = self.table.lookup(phase)
        qpos, qvel = physics.qpos, physics.qvel
        qpos[ids, 0] = 0.0
        qpos[ids, 1] = height + ground - physics.rest_height
        qpos[ids, 2] = self.gait.config.lean
        qpos[ids, 3:] = angles
        qvel[ids, 0] = self.gait.config.speed
        qvel[ids, 1] = self.gait.root_vertical_velocity(phase)
        qvel[ids, 2] = 0.0
        qvel[ids, 3:] = velocities
        physics.ctrl[ids] = np.clip(angles, self._ctrl_low, self._ctrl_high)
        physics.start_warning_counts(ids)
        clip = self.bodies(phase)
        root = np.stack([np.zeros(len(ids)), qpos[ids, 1] + physics.rest_height], axis=-1)
        return root[:, None, :] + clip[..., :2], clip[..., 2:]
