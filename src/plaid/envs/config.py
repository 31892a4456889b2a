"""The task's configuration: :class:`EnvConfig`, every field of which can be set from YAML or the
CLI (its field names are the ``env`` section of a config file and part of every stage key)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from plaid.motion.reference import GaitConfig
from plaid.physics import terrain as terrains
from plaid.physics.ground import GROUNDS
from plaid.physics.terrain import TerrainGrid
from plaid.task.levels import CurriculumConfig
from plaid.task.reward import RewardConfig

ACTION_MODES = ("absolute", "residual")

TRAINING_ONLY: tuple[str, ...] = (
    "stall_seconds", "sink_depth", "curriculum", "train_terrains",
    "reward.speed_gate", "reward.train_weights", "reward.foothold",
)
"""The fields of :class:`EnvConfig` that shape training only (a dotted name is a field of a
section): the stall and sink terminations, the terrain curriculum, the training-only terrain
overrides, and the reward's speed gate, training weights and foothold shaping. Each one's
default is "off"; :meth:`EnvConfig.for_evaluation` sets them all back to it."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the task; every field can be set from YAML or the CLI."""

    terrain: str = "flat"
    """Terrain of every env: one of the registered terrains (see plaid.physics.terrain)."""
    terrain_params: dict = field(default_factory=dict)
    """Overrides of the terrain config, e.g. {"angle_deg": [20, 25]} for incline."""
    train_terrains: dict = field(default_factory=dict)
    """Training-only terrain overrides, terrain -> fields, e.g. ``{"incline": {"ramp_length":
    [6, 10]}}``: applied (over ``terrain_params``) to every env of that terrain while training,
    a multi-task stage's envs included. Evaluation and scoring never use them."""
    grid: TerrainGrid = TerrainGrid()
    """Terrain sampling and extent."""
    ground: str = "heightfield"
    """How the terrain collides: ``heightfield`` (one MuJoCo height field over the whole grid)
    or ``boxes`` (boxes along the profile's straight pieces near the biped: the same surface,
    half the contacts, a cheaper step; plaid.physics.ground)."""
    ground_boxes: int = 72
    """Boxes of a ``boxes`` ground: enough for every straight piece within 3 m of the biped (a
    slope changes every 10 cm: about 61 pieces)."""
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
    stall_seconds: float = 0.0
    """Stall termination: every this many seconds of an episode the root must have advanced
    ``stall_distance`` since the last check, or the episode ends as a fall; 0: off. Evaluation
    never uses it."""
    stall_distance: float = 0.5
    """Metres the root must advance in each ``stall_seconds`` window."""
    sink_depth: float = 0.0
    """Sink termination: a foot's origin (its ankle) more than this far (m) below the terrain's
    surface, the ground with its gaps filled (``plaid.physics.terrain.surface``), ends the
    episode as a fall at once, not when the body reaches the bottom of the gap; 0: off.
    Evaluation never uses it."""
    curriculum: CurriculumConfig = CurriculumConfig()
    """The terrain difficulty curriculum (``plaid.task.levels``); evaluation never uses it."""

    def __post_init__(self) -> None:
        terrains.terrain_spec(self.terrain)  # raises on an unknown terrain, naming the known ones
        terrains.check_fits(self.terrain, terrains.make_config(self.terrain, self.terrain_params),
                            self.grid)
        if not isinstance(self.train_terrains, dict):
            raise ValueError(f"train_terrains must be a mapping terrain -> fields, got "
                             f"{self.train_terrains!r}")
        for kind, params in self.train_terrains.items():
            terrains.terrain_spec(kind)
            if not isinstance(params, dict):
                raise ValueError(f"train_terrains.{kind} must be a mapping of {kind}'s fields, "
                                 f"got {params!r}")
            terrains.check_fits(kind, self.terrain_config(kind), self.grid)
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
        if not self.stall_seconds >= 0:
            raise ValueError(f"stall_seconds must be >= 0, got {self.stall_seconds}")
        if self.stall_seconds and round(self.stall_seconds * self.control_hz) < 1:
            raise ValueError(f"stall_seconds must be 0 or at least one control step "
                             f"(1/{self.control_hz:g} s), got {self.stall_seconds}")
        if not self.stall_distance >= 0:
            raise ValueError(f"stall_distance must be >= 0, got {self.stall_distance}")
        if not self.sink_depth >= 0:
            raise ValueError(f"sink_depth must be >= 0 (0: off), got {self.sink_depth}")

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
        return int(round(self.stall_seconds * self.control_hz))

    def terrain_config(self, kind: str) -> object:
        """The config of terrain ``kind`` in this task: ``terrain_params`` belong to the task's
        own ``terrain``; every other kind (the other tasks of a multi-task run or evaluation)
        has its defaults; ``train_terrains[kind]`` goes over either."""
        params = dict(self.terrain_params) if kind == self.terrain else {}
        params.update(self.train_terrains.get(kind, {}))
        return terrains.make_config(kind, params)

    def on_terrain(self, kind: str) -> "EnvConfig":
        """This config with ``kind`` as its terrain: ``terrain_params`` belong to its own
        terrain, so another kind starts from that kind's defaults."""
        if kind == self.terrain:
            return self
        return dataclasses.replace(self, terrain=kind, terrain_params={})

    def for_evaluation(self) -> "EnvConfig":
        """This task as it is measured: every field of :data:`TRAINING_ONLY` at its default (no
        stall or sink termination, no curriculum (full ranges), no training-only terrains, and
        the reward without its speed gate, training weights or foothold shaping), so that the
        score is the imitation reward alone whatever shaping trained the policy."""
        return at_defaults(self, TRAINING_ONLY)


def at_defaults(config: object, names: tuple[str, ...]) -> object:
    """The dataclass ``config`` with each field of ``names`` at its declared default; a dotted
    name (``reward.foothold``) is a field of one of its sections."""
    changes: dict[str, object] = {}
    sections: dict[str, list[str]] = {}
    for name in names:
        head, _, rest = name.partition(".")
        if rest:
            sections.setdefault(head, []).append(rest)
        else:
            changes[head] = _default(type(config), head)
    for head, inner in sections.items():
        changes[head] = at_defaults(getattr(config, head), tuple(inner))
    return dataclasses.replace(config, **changes)


def _default(cls: type, name: str) -> object:
    (spec,) = [f for f in dataclasses.fields(cls) if f.name == name]
    return spec.default_factory() if spec.default is dataclasses.MISSING else spec.default
