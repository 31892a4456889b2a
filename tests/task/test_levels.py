"""The progress rules against hand-computed values, then in the real env: the stall and sink
terminations fire where they should and only there, and the curriculum levels move up and down
as specified."""

import dataclasses

import numpy as np
import pytest

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.physics.biped import BODIES, NUM_JOINTS
from plaid.task import observations as obs_layout
from plaid.task.levels import CurriculumConfig, next_levels, stalled, sunk
from plaid.task.shaping import TrainingShaping

CURRICULUM = CurriculumConfig(enabled=True, start=0.5, step=0.1, up_fraction=0.8,
                              down_fraction=0.4)


def test_levels_move_up_on_a_crossing_and_down_on_a_fall_or_a_stall_by_hand():
    # 15 s episodes at 1 m/s: up needs >= 12 m without failing, down is < 6 m or a failure
    levels = np.array([0.5, 0.5, 0.5, 0.5, 0.95, 0.05, 0.5])
    failed = np.array([False, True, False, False, False, True, True])
    distance = np.array([12.0, 14.0, 5.9, 8.0, 13.0, 1.0, 20.0])
    seconds = np.full(7, 15.0)
    got = next_levels(CURRICULUM, levels, failed, distance, seconds, 1.0)
    # crossed: up; fell far: down; short: down; in between: stays; capped at 1 and 0
    np.testing.assert_allclose(got, [0.6, 0.4, 0.4, 0.5, 1.0, 0.0, 0.4])


def test_levels_use_the_episode_duration_and_target_speed():
    # a 5 s episode at 2 m/s must cover 8 m to move up
    got = next_levels(CURRICULUM, np.array([0.5, 0.5]), np.array([False, False]),
                      np.array([8.0, 7.9]), np.array([5.0, 5.0]), 2.0)
    np.testing.assert_allclose(got, [0.6, 0.5])


def test_stalled_checks_only_at_window_ends_by_hand():
    x = np.array([0.2, 0.2, 0.9, 0.2, 0.0])
    start = np.zeros(5)
    steps = np.array([60, 59, 60, 120, 0])
    got = stalled(x, start, steps, window_steps=60, min_distance=0.5)
    # at a window end with 0.2 m: stalled; mid-window: not yet; 0.9 m: moving; step 0: never
    assert got.tolist() == [True, False, False, True, False]
    assert not stalled(x, start, steps, window_steps=0, min_distance=0.5).any()


def test_sunk_compares_each_foot_with_the_surface_under_it_by_hand():
    # the surface rises 1 m per metre from x = 0 on a 0.1 m grid: 0.35 m under x = 0.35
    surface = np.tile(np.arange(11) * 0.1, (3, 1))
    feet = np.array([
        [[0.35, 0.30], [0.0, 0.5]],    # 5 cm below at 0.35 m: more than 0.04 -> sunk
        [[0.35, 0.32], [0.5, 0.47]],   # 3 cm below each: within 0.04
        [[0.0, 0.0], [0.95, 0.90]],    # the second foot, 5 cm below at 0.95 m -> sunk
    ])
    assert sunk(feet, surface, 0.0, 0.1, 0.04).tolist() == [True, False, True]
    assert not sunk(feet, surface, 0.0, 0.1, 0.0).any()  # 0: off


@pytest.mark.parametrize("bad", [dict(start=1.5), dict(step=0.0), dict(step=1.5),
                                 dict(up_fraction=0.3, down_fraction=0.5)])
def test_bad_curriculum_configs_name_the_field(bad):
    with pytest.raises(ValueError, match="curriculum"):
        CurriculumConfig(**bad)


def test_bad_stall_settings_are_rejected():
    with pytest.raises(ValueError, match="stall_seconds"):
        TrainingShaping(stall_seconds=-1.0)
    with pytest.raises(ValueError, match="training.stall_seconds"):
        EnvConfig(training=TrainingShaping(stall_seconds=0.001))  # less than one control step
    with pytest.raises(ValueError, match="stall_distance"):
        TrainingShaping(stall_distance=-0.1)
    with pytest.raises(ValueError, match="sink_depth"):
        TrainingShaping(sink_depth=-0.05)


def _run(env: BipedVectorEnv, steps: int, actions=None):
    """Step with zero actions (the clip's pose in residual mode), collecting the infos."""
    actions = np.zeros((env.num_envs, NUM_JOINTS)) if actions is None else actions
    infos = []
    for _ in range(steps):
        *_, terminated, truncated, info = env.step(actions)
        infos.append((terminated.copy(), truncated.copy(), info))
    return infos


def test_stall_termination_fires_on_a_biped_held_in_place():
    # the clip's pose tracked in place with no forward push: the root advances only by the
    # initial velocity, far less than 5 m in the first 0.5 s window
    config = EnvConfig(action_mode="residual", episode_seconds=10.0,
                       training=TrainingShaping(stall_seconds=0.5, stall_distance=5.0))
    env = BipedVectorEnv(2, config, num_threads=1, seed=0)
    env.reset(seed=0)
    infos = _run(env, 15)
    terminated, _, info = infos[-1]
    assert terminated.all() and info["stalled"].all() and not info["fallen"].any()
    for earlier_terminated, _, earlier in infos[:-1]:
        assert not earlier["stalled"].any() and not earlier_terminated.any()


def test_stall_termination_does_not_fire_on_a_biped_that_advances():
    # the same 15 steps: at 1 m/s the root covers ~0.5 m, more than the 0.1 m asked
    config = EnvConfig(action_mode="residual", episode_seconds=10.0,
                       training=TrainingShaping(stall_seconds=0.5, stall_distance=0.1))
    env = BipedVectorEnv(2, config, num_threads=1, seed=0)
    env.reset(seed=0)
    infos = _run(env, 15)
    assert not any(info["stalled"].any() for *_, info in infos)
    off = BipedVectorEnv(2, EnvConfig(action_mode="residual", episode_seconds=10.0),
                         num_threads=1, seed=0)
    off.reset(seed=0)
    assert not any(info["stalled"].any() for *_, info in _run(off, 15))


def _lowered_into_a_gap(config: EnvConfig) -> BipedVectorEnv:
    """Two bipeds on gaps, the first moved so that its right foot is over the middle of a gap,
    and 0.2 m down: the foot is 13 cm below the surface, far above the gap's bottom (85-90 cm),
    and nothing touches the ground."""
    env = BipedVectorEnv(2, config, num_threads=1, seed=4)
    obs, _ = env.reset(seed=4)
    profile = env.profiles[0]
    first_gap = np.flatnonzero(profile.heights < -0.5)[0]
    x_gap = profile.grid.x[first_gap + 5]  # 12.5 cm into a gap at least 25 cm wide
    foot = obs_layout.BODY_POSITIONS.start + 2 * BODIES.index("right_foot")
    qpos = env.physics.qpos
    qpos[0, 0] = x_gap - obs[0, foot]  # the observation has the foot's x relative to the root
    qpos[0, 1] -= 0.2
    return env


def test_sink_termination_ends_the_episode_of_a_foot_in_a_gap_at_once():
    config = EnvConfig(terrain="gaps", action_mode="residual", episode_seconds=10.0,
                       training=TrainingShaping(sink_depth=0.05))
    *_, (terminated, _, info) = _run(_lowered_into_a_gap(config), 1)
    assert terminated.tolist() == [True, False]
    assert info["sunk"].tolist() == [True, False] and not info["fallen"].any()
    # without the rule the same biped is still falling into the gap, not yet fallen
    off = _lowered_into_a_gap(dataclasses.replace(config, training=TrainingShaping()))
    *_, (terminated, _, info) = _run(off, 1)
    assert not terminated.any() and not info["sunk"].any()


def test_sink_termination_never_fires_on_flat_ground_or_in_evaluation():
    config = EnvConfig(action_mode="residual", episode_seconds=10.0,
                       training=TrainingShaping(sink_depth=0.02))
    env = BipedVectorEnv(2, config, num_threads=1, seed=0)
    env.reset(seed=0)
    assert not any(info["sunk"].any() for *_, info in _run(env, 30))
    assert config.for_evaluation().training.sink_depth == 0.0


def _rise_deg(profile) -> float:
    return float(np.degrees(np.arctan(np.diff(profile.heights)[-1] / profile.grid.dx)))


def test_curriculum_levels_set_the_terrain():
    # at level 0.5 the incline has half its angle: 10-12.5 degrees
    config = EnvConfig(terrain="incline", training=TrainingShaping(
        curriculum=CurriculumConfig(enabled=True, start=0.5)))
    env = BipedVectorEnv(3, config, num_threads=1, seed=1)
    env.reset(seed=1)
    np.testing.assert_array_equal(env.levels, [0.5, 0.5, 0.5])
    assert all(10.0 - 1e-6 <= _rise_deg(p) <= 12.5 + 1e-6 for p in env.profiles)


def test_curriculum_levels_move_with_the_outcome():
    # level 0 of the incline is level ground; in 0.5 s episodes a biped that holds on covers
    # more than the 0.3 m asked to move up
    curriculum = CurriculumConfig(enabled=True, start=0.0, step=0.25, up_fraction=0.6,
                                  down_fraction=0.4)
    config = EnvConfig(terrain="incline", action_mode="residual", episode_seconds=0.5,
                       training=TrainingShaping(curriculum=curriculum))
    env = BipedVectorEnv(2, config, num_threads=1, seed=1)
    env.reset(seed=1)
    assert all(abs(_rise_deg(p)) < 1e-9 for p in env.profiles)
    infos = _run(env, 15)
    terminated, truncated, info = infos[-1]
    assert truncated.all() and not terminated.any()
    assert (info["x"] >= 0.3).all()
    np.testing.assert_allclose(info["level"], [0.25, 0.25])
    # the next episode is on the steeper terrain: 5-6.25 degrees
    assert all(5.0 - 1e-6 <= _rise_deg(p) <= 6.25 + 1e-6 for p in env.profiles)
    # an env that falls goes down: collapse every joint
    config = EnvConfig(terrain="incline", action_mode="residual", episode_seconds=10.0,
                       training=TrainingShaping(
                           curriculum=CurriculumConfig(enabled=True, start=0.5, step=0.25)))
    env2 = BipedVectorEnv(1, config, num_threads=1, seed=1)
    env2.reset(seed=1)
    for *_, info in _run(env2, 300, actions=np.full((1, NUM_JOINTS), -1.0)):
        if info["fallen"].any():
            break
    assert info["fallen"].all()
    np.testing.assert_allclose(info["level"], [0.25])


def test_without_a_curriculum_every_level_is_the_full_range():
    env = BipedVectorEnv(2, EnvConfig(terrain="incline"), num_threads=1, seed=1)
    env.reset(seed=1)
    np.testing.assert_array_equal(env.levels, [1.0, 1.0])
    assert all(20.0 - 1e-6 <= _rise_deg(p) <= 25.0 + 1e-6 for p in env.profiles)


def test_levels_survive_get_state_and_set_state():
    config = EnvConfig(terrain="steps", action_mode="residual", episode_seconds=0.5,
                       training=TrainingShaping(
                           curriculum=CurriculumConfig(enabled=True, start=0.3)))
    env = BipedVectorEnv(2, config, num_threads=1, seed=2)
    env.reset(seed=2)
    _run(env, 20)
    state = env.get_state()
    other = BipedVectorEnv(2, config, num_threads=1, seed=9)
    other.reset(seed=9)
    other.set_state(state)
    np.testing.assert_array_equal(other.levels, env.levels)
    a, b = _run(env, 20), _run(other, 20)
    np.testing.assert_array_equal(a[-1][2]["level"], b[-1][2]["level"])
    np.testing.assert_array_equal(a[-1][2]["x"], b[-1][2]["x"])
