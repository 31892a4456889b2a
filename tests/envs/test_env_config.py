"""EnvConfig: a bad config is a clear error, and the training-only section: for_evaluation
resets exactly the fields of ``training``, each to its default, and every one of those defaults
is off."""

import dataclasses

import pytest

from plaid.envs.config import EnvConfig
from plaid.motion.reference import GaitConfig
from plaid.physics.terrain import TerrainGrid
from plaid.task.levels import CurriculumConfig
from plaid.task.reward import RewardConfig, RewardScales, RewardWeights
from plaid.task.shaping import TrainingShaping

SKEWED = RewardWeights(pose=0.4, joint_velocity=0.05, velocity=0.25, end_effector=0.15,
                       root_height=0.1, torque=0.05)

# every field away from its default
TRAINING = EnvConfig(
    terrain="incline", terrain_params={"angle_deg": [5.0, 6.0]}, grid=TerrainGrid(length=60.0),
    ground="boxes", ground_boxes=40, control_hz=60.0, substeps=8, episode_seconds=20.0,
    random_start_phase=False, action_mode="residual", residual_scale=0.3,
    reward=RewardConfig(weights=SKEWED, scales=RewardScales(pose=3.0), target_speed=1.2),
    gait=GaitConfig(speed=1.1), max_joint_speed=150.0,
    training=TrainingShaping(stall_seconds=2.0, stall_distance=0.3, sink_depth=0.1,
                             curriculum=CurriculumConfig(enabled=True, start=0.2),
                             terrains={"incline": {"ramp_length": [6, 10]}}, speed_gate=0.5,
                             reward_weights=SKEWED, foothold=0.3),
)


def _fields(config: object, prefix: str = "") -> dict[str, object]:
    """Dotted name -> value of every field, into the training section."""
    out = {}
    for f in dataclasses.fields(config):
        name, value = prefix + f.name, getattr(config, f.name)
        if name == "training":
            out.update(_fields(value, name + "."))
        else:
            out[name] = value
    return out


def test_every_field_of_the_example_is_away_from_its_default():
    defaults, training = _fields(EnvConfig()), _fields(TRAINING)
    assert {k for k in defaults if defaults[k] == training[k]} == set()


def test_for_evaluation_resets_exactly_the_training_section_to_its_defaults():
    before, after = _fields(TRAINING), _fields(TRAINING.for_evaluation())
    assert {k for k in before if before[k] != after[k]} == \
        {k for k in before if k.startswith("training.")}
    assert TRAINING.for_evaluation().training == TrainingShaping()
    assert TRAINING.for_evaluation().for_evaluation() == TRAINING.for_evaluation()


def test_the_training_only_defaults_are_off():
    off = TrainingShaping()
    assert off.stall_seconds == 0.0 and off.sink_depth == 0.0
    assert off.curriculum == CurriculumConfig() and not off.curriculum.enabled
    assert off.terrains == {} and off.reward_weights is None
    assert off.speed_gate == 0.0 and off.foothold == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(terrain="lava"), "flat, incline, steps, slopes, gaps, mixed"),
        (dict(action_mode="torque"), "absolute"),
        (dict(substeps=0), "substeps"),
        (dict(terrain="incline", terrain_params={"angle": 3}), "angle_deg"),
        (dict(terrain="gaps", terrain_params={"gap_width": [0.3, 0.2]}), "gaps.gap_width"),
        (dict(training=TrainingShaping(terrains={"lava": {}})), "flat, incline"),
        (dict(training=TrainingShaping(terrains={"incline": {"ramp_length": [6, 1]}})),
         "incline.ramp_length"),
        (dict(training=TrainingShaping(stall_seconds=0.001)), "training.stall_seconds"),
        (dict(ground="plane"), "ground must be one of heightfield, boxes"),
        (dict(ground_boxes=0), "ground_boxes"),
    ],
)
def test_bad_config_is_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EnvConfig(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(terrains={"incline": [6, 10]}), "terrains.incline"),
        (dict(terrains=[("incline", {})]), "terrains must be a mapping"),
        (dict(stall_seconds=-1.0), "stall_seconds"),
        (dict(stall_distance=-0.1), "stall_distance"),
        (dict(sink_depth=-0.05), "sink_depth"),
        (dict(speed_gate=1.5), "speed_gate"),
        (dict(foothold=-0.1), "foothold"),
    ],
)
def test_bad_training_shaping_is_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrainingShaping(**kwargs)
