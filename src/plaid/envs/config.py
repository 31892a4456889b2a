"""The task's configuration: :class:`EnvConfig`, every field of which can be set from YAML or the
CLI (its field names are the ``env`` section of a config file and part of every stage key)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

from plaid.compat import ENV_FIELDS_MOVED
from plaid.motion.reference import GaitConfig
from plaid.physics import terrain as terrains
from plaid.physics.ground import GROUNDS
from plaid.physics.terrain import TerrainGrid
from plaid.task.reward import RewardConfig
from plaid.task.shaping import TrainingShaping

ACTION_MODES = ("absolute", "residual")


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the task; every field can be set from YAML or the CLI."""

    moved_fields: ClassVar[dict[str, str]] = ENV_FIELDS_MOVED
    """Fields an older plaid named otherwise, read under their new names (``plaid.compat``)."""

    terrain: str = "flat"
    """Terrain of every env: one of the registered terrains (see plaid.physics.terrain)."""
    terrain_params: dict = field(default_factory=dict)
    """Overrides of the terrain config, e.g. {"angle_deg": [20, 25]} for incline."""
    grid: TerrainGrid = TerrainGrid()
    """Terrain sampling and extent."""
    ground: str = "heightfield"
    """How the terrain collides: ``heightfield`` (one MuJoCo height field over the whole grid)
    or ``boxes`` (boxes along the profile's straight pieces near the biped: the same surface,
    half the contacts, a cheaper step; plaid.physics.ground)."""
    ground_boxes: int = 72
    """Boxes of a ``boxes`` ground: enough for every straight piece within 3 m of the biped (a
    slope changes every 10 cm: about 61 pieces). A vector env whose terrains need more (a
    registered terrain of smooth bumps) gets more: ``plaid.envs.terrain_bank.ground_boxes``."""
    control_hz: float = 30.0
    """Actions per simulated second."""
    substeps: int = 16
    """Physics steps per action; the timestep is 1 / (control_hz * substeps) (2.08 ms)."""
    episode_seconds: float = 100.0
    """Longest episode (s); the paper evaluates over 100 s."""
    random_start_phase: bool = True
    """Start each episode at a random phase of the clip (else at phase 0)."""
    action_mode: str = "absolute"
    """absolute: actions map [-1, 1] to each joint's range; residual: the clip's pose plus
    residual_scale * action."""
    residual_scale: float = 0.5
    """Radians per unit action in residual mode."""
    reward: RewardConfig = RewardConfig()
    gait: GaitConfig = GaitConfig()
    max_joint_speed: float = 200.0
    """A joint or root velocity above this (rad/s or m/s) counts as a physics failure."""
    training: TrainingShaping = TrainingShaping()
    """What shapes training only (``plaid.task.shaping``): the stall and sink terminations, the
    terrain curriculum, training terrains, the speed gate, the training reward's weights and
    foothold shaping. Evaluation drops it (:meth:`for_evaluation`)."""

    def __post_init__(self) -> None:
        terrains.terrain_spec(self.terrain)  # raises on an unknown terrain, naming the known ones
        terrains.check_fits(self.terrain, terrains.make_config(self.terrain, self.terrain_params),
                            self.grid)
        for name in self.training.terrains:
            terrains.terrain_spec(name)
            terrains.check_fits(name, self.terrain_config(name), self.grid)
        if self.ground not in GROUNDS:
            raise ValueError(f"ground must be one of {', '.join(GROUNDS)}, got {self.ground!r}")
        if not isinstance(self.ground_boxes, int) or self.ground_boxes < 1:
            raise ValueError(f"ground_boxes must be an integer >= 1, got {self.ground_boxes!r}")
        if self.action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode {self.action_mode!r} is not one of {ACTION_MODES}")
        if not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {self.substeps!r}")
        if self.control_hz <= 0:
            raise ValueError(f"control_hz must be > 0, got {self.control_hz}")
        if self.episode_seconds <= 0:
            raise ValueError(f"episode_seconds must be > 0, got {self.episode_seconds}")
        if self.residual_scale <= 0:
            raise ValueError(f"residual_scale must be > 0, got {self.residual_scale}")
        stall = self.training.stall_seconds
        if stall and round(stall * self.control_hz) < 1:
            raise ValueError(f"training.stall_seconds must be 0 or at least one control step "
                             f"(1/{self.control_hz:g} s), got {stall}")

    @property
    def control_dt(self) -> float:
        return 1.0 / self.control_hz

    @property
    def timestep(self) -> float:
        return 1.0 / (self.control_hz * self.substeps)

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.episode_seconds * self.control_hz))

    @property
    def stall_steps(self) -> int:
        """Control steps of a stall window (0: no stall termination)."""
        return int(round(self.training.stall_seconds * self.control_hz))

    def terrain_config(self, name: str) -> object:
        """The config of terrain ``name`` in this task: ``terrain_params`` belong to the task's
        own ``terrain``; every other terrain (the other tasks of a multi-task run or evaluation)
        has its defaults; ``training.terrains[name]`` goes over either."""
        params = dict(self.terrain_params) if name == self.terrain else {}
        params.update(self.training.terrains.get(name, {}))
        return terrains.make_config(name, params)

    def on_terrain(self, name: str) -> "EnvConfig":
        """This config with ``name`` as its terrain: ``terrain_params`` belong to its own
        terrain, so another terrain starts from its defaults."""
        if name == self.terrain:
            return self
        return dataclasses.replace(self, terrain=name, terrain_params={})

    def for_evaluation(self) -> "EnvConfig":
        """This task as it is measured: the ``training`` section at its defaults (no stall or
        sink termination, no curriculum (full ranges), no training terrains, and the reward
        without its speed gate, training weights or foothold shaping), so that the score is the
        imitation reward alone whatever shaping trained the policy."""
        return dataclasses.replace(self, training=TrainingShaping())
