"""What shapes training and nothing else: the ``env.training`` section, :class:`TrainingShaping`.

    env:
      training:
        stall_seconds: 2.0                       # 0.5 m every 2 s, or the episode ends as a fall
        curriculum: {enabled: true}              # terrain levels that follow each env's progress
        terrains: {incline: {ramp_length: [6, 10]}}  # training inclines end
        reward_weights: {velocity: 0.4, pose: 0.25}  # the training reward's weights
        foothold: 0.25                           # a sole over a gap's edge costs a quarter

Every field's default is "off". Evaluation and scoring run the task with the whole section at
its defaults (``EnvConfig.for_evaluation``), so a score is the imitation reward on the paper's
terrains whatever shaped the policy. The stall and sink rules and the curriculum are in
:mod:`plaid.task.levels`, the speed gate and foothold shaping in :mod:`plaid.task.reward`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from plaid.task.levels import CurriculumConfig
from plaid.task.reward import RewardWeights


@dataclass(frozen=True)
class TrainingShaping:
    """The training-only shaping of a task; evaluation drops it (every field to its default)."""

    stall_seconds: float = 0.0
    """Stall termination: every this many seconds of an episode the root must have advanced
    ``stall_distance`` since the last check, or the episode ends as a fall; 0: off."""
    stall_distance: float = 0.5
    """Metres the root must advance in each ``stall_seconds`` window."""
    sink_depth: float = 0.0
    """Sink termination: a foot's origin (its ankle) more than this far (m) below the terrain's
    surface, the ground with its gaps filled (``plaid.physics.terrain.surface``), ends the
    episode as a fall at once, not when the body reaches the bottom of the gap; 0: off."""
    curriculum: CurriculumConfig = CurriculumConfig()
    """The terrain difficulty curriculum (``plaid.task.levels``)."""
    terrains: dict = field(default_factory=dict)
    """Terrain overrides, terrain -> fields, e.g. ``{"incline": {"ramp_length": [6, 10]}}``:
    applied (over ``env.terrain_params``) to every env of that terrain, a multi-task stage's
    envs included."""
    speed_gate: float = 0.0
    """Progress shaping: the reward's weighted sum is multiplied by ``1 - g + g * clip(v /
    target, 0, 1)`` for the forward centre-of-mass speed v, so that with g = 1 standing pays
    nothing and imitation pays in proportion to progress; 0 (the paper's): no gate."""
    reward_weights: RewardWeights | None = None
    """Weights of the training reward, when set (over the defaults of ``RewardWeights``; they
    must sum to 1); scores stay on ``env.reward.weights``, so that a stage trained on other
    weights is scored on the same reward as every other. The main job's incline expert pays
    speed more (docs/DECISIONS.md, "A faster climb")."""
    foothold: float = 0.0
    """Foothold shaping: each heel or toe sphere that bears on nothing, at the ground's level
    over a gap (``plaid.task.reward.hanging_soles``), costs this share of the step's reward,
    down to 0. It asks for feet placed clear of a gap's edges, after Extreme Parkour's
    feet-edge reward (Cheng et al., 2023); 0 (the paper's): none."""

    def __post_init__(self) -> None:
        if not self.stall_seconds >= 0:
            raise ValueError(f"stall_seconds must be >= 0, got {self.stall_seconds}")
        if not self.stall_distance >= 0:
            raise ValueError(f"stall_distance must be >= 0, got {self.stall_distance}")
        if not self.sink_depth >= 0:
            raise ValueError(f"sink_depth must be >= 0 (0: off), got {self.sink_depth}")
        if not isinstance(self.terrains, dict):
            raise ValueError(f"terrains must be a mapping terrain -> fields, got "
                             f"{self.terrains!r}")
        for name, params in self.terrains.items():
            if not isinstance(params, dict):
                raise ValueError(f"terrains.{name} must be a mapping of {name}'s fields, "
                                 f"got {params!r}")
        if not 0.0 <= self.speed_gate <= 1.0:
            raise ValueError(f"speed_gate must be in [0, 1], got {self.speed_gate!r}")
        if not 0.0 <= self.foothold <= 1.0:
            raise ValueError(f"foothold must be in [0, 1], got {self.foothold!r}")
