"""EnvConfig: a bad config is a clear error, and the training-only declaration: for_evaluation
resets exactly the fields of TRAINING_ONLY, each to its default, and every one of those
defaults is off."""

import dataclasses

import pytest

from plaid.envs.config import TRAINING_ONLY, EnvConfig
from plaid.motion.reference import GaitConfig
from plaid.physics.terrain import TerrainGrid
from plaid.task.levels import CurriculumConfig
from plaid.task.reward import RewardConfig, RewardScales, RewardWeights

SKEWED = RewardWeights(pose=0.4, joint_velocity=0.05, velocity=0.25, end_effector=0.15,
                       root_height=0.1, torque=0.05)

# every field away from its default
TRAINING = EnvConfig(
    terrain="incline", terrain_params={"angle_deg": [5.0, 6.0]},
    train_terrains={"incline": {"ramp_length": [6, 10]}}, grid=TerrainGrid(length=60.0),
    ground="boxes", ground_boxes=40, control_hz=60.0, substeps=8, episode_seconds=20.0,
    random_start_phase=False, action_mode="residual", residual_scale=0.3,
    reward=RewardConfig(weights=SKEWED, scales=RewardScales(pose=3.0), target_speed=1.2,
                        speed_gate=0.5, train_weights=SKEWED, foothold=0.3),
    gait=GaitConfig(speed=1.1), max_joint_speed=150.0, stall_seconds=2.0, stall_distance=0.3,
    sink_depth=0.1, curriculum=CurriculumConfig(enabled=True, start=0.2),
)


def _fields(config: object, prefix: str = "") -> dict[str, object]:
    """Dotted name -> value, into the sections that TRAINING_ONLY reaches into."""
    out = {}
    for f in dataclasses.fields(config):
        name, value = prefix + f.name, getattr(config, f.name)
        if any(t.startswith(name + ".") for t in TRAINING_ONLY):
            out.update(_fields(value, name + "."))
        else:
            out[name] = value
    return out


def test_every_field_of_the_example_is_away_from_its_default():
    defaults, training = _fields(EnvConfig()), _fields(TRAINING)
    assert {k for k in defaults if defaults[k] == training[k]} == set()


def test_for_evaluation_resets_exactly_the_training_only_fields_to_their_defaults():
    before, after, defaults = _fields(TRAINING), _fields(TRAINING.for_evaluation()), \
        _fields(EnvConfig())
    assert {k for k in before if before[k] != after[k]} == set(TRAINING_ONLY)
    assert {k: after[k] for k in TRAINING_ONLY} == {k: defaults[k] for k in TRAINING_ONLY}
    assert TRAINING.for_evaluation().for_evaluation() == TRAINING.for_evaluation()


def test_the_training_only_defaults_are_off():
    measured = TRAINING.for_evaluation()
    assert measured.stall_seconds == 0.0 and measured.sink_depth == 0.0
    assert measured.curriculum == CurriculumConfig() and not measured.curriculum.enabled
    assert measured.train_terrains == {}
    assert measured.reward == dataclasses.replace(TRAINING.reward, speed_gate=0.0,
                                                  train_weights=None, foothold=0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(terrain="lava"), "flat, incline, steps, slopes, gaps, mixed"),
        (dict(action_mode="torque"), "absolute"),
        (dict(substeps=0), "substeps"),
        (dict(terrain="incline", terrain_params={"angle": 3}), "angle_deg"),
        (dict(terrain="gaps", terrain_params={"gap_width": [0.3, 0.2]}), "gaps.gap_width"),
        (dict(train_terrains={"lava": {}}), "flat, incline"),
        (dict(train_terrains={"incline": [6, 10]}), "train_terrains.incline"),
        (dict(train_terrains={"incline": {"ramp_length": [6, 1]}}), "incline.ramp_length"),
        (dict(train_terrains=[("incline", {})]), "train_terrains"),
        (dict(ground="plane"), "ground must be one of heightfield, boxes"),
        (dict(ground_boxes=0), "ground_boxes"),
    ],
)
def test_bad_config_is_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EnvConfig(**kwargs)
