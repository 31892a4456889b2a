"""The vector env's terrains (plaid.envs.terrain_bank): one per env and a new one every
episode, observed ahead, training-only overrides, ground boxes, and seeded repeats."""

import numpy as np
import pytest

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.physics.biped import NUM_JOINTS
from plaid.physics.terrain import make_config
from plaid.task import observations as O
from plaid.task.shaping import TrainingShaping


def test_each_env_has_its_own_terrain_and_a_new_one_every_episode():
    env = BipedVectorEnv(2, EnvConfig(episode_seconds=0.1), terrains_per_env=["flat", "gaps"],
                         seed=0)
    env.reset(seed=0)
    assert env.profiles[0].terrain == "flat" and env.profiles[1].terrain == "gaps"
    assert env.profiles[1].heights.min() < -0.8
    first = env.profiles[1].heights.copy()
    data = env.models[1].hfield_data
    grid = env.config.grid
    np.testing.assert_allclose(data[: grid.num_points] * (grid.z_max - grid.z_min) + grid.z_min,
                               first, atol=1e-4)
    assert np.all(env.models[0].hfield_data == env.models[0].hfield_data[0])
    for _ in range(3):  # the 0.1 s episodes end after 3 steps
        env.step(env.reference_actions())
    assert not np.array_equal(env.profiles[1].heights, first)


def test_terrain_observation_samples_the_ground_ahead():
    env = BipedVectorEnv(1, EnvConfig(terrain="incline"), seed=0)
    obs, _ = env.reset(seed=0)
    prof = env.profiles[0]
    x_root = env.physics.body_kinematics()[0][0, 0, 0]
    expected = prof.height_at(x_root + O.TERRAIN_OFFSETS) - prof.height_at(x_root)
    np.testing.assert_allclose(obs[0, O.TERRAIN], expected, atol=1e-5)
    assert obs[0, O.TERRAIN][-1] > 0.1  # the incline rises ahead (it starts 2 m out)


def test_training_terrains_apply_to_training_envs_of_their_terrain_and_never_to_evaluation():
    ramps = {"ramp_length": [6.0, 10.0]}
    cfg = EnvConfig(terrain="steps", terrain_params={"step_height": [0.1, 0.1]},
                    training=TrainingShaping(terrains={"incline": ramps,
                                                       "steps": {"up_probability": 1.0}}))
    # over terrain_params for the env's own terrain, alone for the other terrains
    assert cfg.terrain_config("steps").step_height == (0.1, 0.1)
    assert cfg.terrain_config("steps").up_probability == 1.0
    assert cfg.terrain_config("incline").ramp_length == (6.0, 10.0)
    assert cfg.terrain_config("gaps") == make_config("gaps")
    measured = cfg.for_evaluation()
    assert measured.training.terrains == {}
    assert measured.terrain_config("incline").ramp_length is None  # the paper's incline
    # a multi-task env builds its incline envs' terrains with the ramps: a top in sight
    env = BipedVectorEnv(2, cfg, terrains_per_env=["incline", "flat"], seed=0)
    env.reset(seed=0)
    slope = np.diff(env.profiles[0].heights) / cfg.grid.dx
    climbing = slope > 0.3
    tops = np.flatnonzero(climbing[:-1] & np.isclose(slope[1:], 0.0))
    assert len(tops) >= 10  # 160 m of 6-10 m inclines and 2-5 m plateaus


def test_on_boxes_the_biped_walks_as_on_the_height_field():
    # the same surface, other contacts (one per foot sphere, not two): a third of a second of
    # tracking the clip on steps ends within 2 mm
    x = {}
    for ground in ("heightfield", "boxes"):
        env = BipedVectorEnv(4, EnvConfig(terrain="steps", ground=ground, action_mode="residual"),
                             num_threads=1, seed=0)
        env.reset(seed=0)
        for _ in range(10):
            _, _, terminated, _, info = env.step(np.zeros((4, NUM_JOINTS)))
            assert not terminated.any()
        x[ground] = info["x"]
    assert (x["boxes"] > 0.15).all()  # it walked
    np.testing.assert_allclose(x["boxes"], x["heightfield"], atol=0.002)


def test_the_boxes_follow_the_biped_and_go_back_to_the_start_at_a_reset():
    from plaid.physics.ground import REACH
    env = BipedVectorEnv(2, EnvConfig(terrain="gaps", ground="boxes", action_mode="residual"),
                         num_threads=1, seed=1)
    env.reset(seed=1)
    boxes = env.bank.boxes
    np.testing.assert_array_equal(boxes.centres, 0.0)
    # env 0 carried forward onto level ground 8 m on: its boxes are laid there at its next step
    profile = env.profiles[0]
    far = next(x for x in np.arange(8.0, 20.0, 0.05)
               if np.all(profile.height_at(np.linspace(x - 1, x + 1, 81)) == 0.0))
    env.physics.qpos[0, 0] = far
    _, _, terminated, _, info = env.step(np.zeros((2, NUM_JOINTS)))
    assert not terminated[0]
    assert boxes.centres[0] == pytest.approx(info["x"][0]) and boxes.centres[1] == 0.0
    assert (np.abs(info["x"] - boxes.centres) <= boxes.half_window - REACH).all()
    env.reset()
    np.testing.assert_array_equal(boxes.centres, 0.0)


def test_a_seeded_reset_repeats_the_terrains_with_the_curriculum_on():
    from plaid.task.levels import CurriculumConfig

    config = EnvConfig(terrain="steps", episode_seconds=1.0, training=TrainingShaping(
        curriculum=CurriculumConfig(enabled=True, start=0.3)))
    env = BipedVectorEnv(2, config, seed=0)
    env.reset(seed=0)
    heights = env.bank.heights.copy()
    for _ in range(90):  # three 1 s episodes: the levels move
        env.step(env.reference_actions())
    assert not np.allclose(env.levels, 0.3)
    env.reset(seed=0)
    np.testing.assert_allclose(env.levels, 0.3)
    np.testing.assert_array_equal(env.bank.heights, heights)


def test_a_terrain_of_more_pieces_than_boxes_gets_a_model_with_room_for_them():
    import dataclasses as dc

    from plaid.envs.terrain_bank import BOX_ROOM, ground_boxes
    from plaid.physics import terrain as T
    from plaid.physics.ground import HALF_WINDOW, pieces_needed, polyline

    boxes = EnvConfig(ground="boxes")
    # every built-in terrain fits the default 72: the same model as before
    assert ground_boxes(boxes, ["flat", "incline", "steps", "slopes", "gaps", "mixed"]) == 72
    # a height field has no boxes to size, whatever its terrains
    assert ground_boxes(EnvConfig(ground_boxes=5), ["ripples"]) == 5

    @dc.dataclass(frozen=True)
    class Ripples:
        amplitude: float = 0.03

    def ripples(rng, x, cfg):  # bends at every 2.5 cm sample: 240 pieces in 6 m
        return cfg.amplitude * np.sin(2 * np.pi * (x - x[0]) / 0.5 + rng.uniform(0, 6.3))

    T.register_terrain("ripples", ripples, Ripples)
    try:
        grid = boxes.grid
        rng = np.random.default_rng(0)
        need = max(pieces_needed(polyline(grid.x, T.generate("ripples", rng, grid).heights)[0],
                                 HALF_WINDOW) for _ in range(8))
        assert need > 200
        assert ground_boxes(boxes, ["ripples", "flat"]) == int(np.ceil(BOX_ROOM * need))
        env = BipedVectorEnv(2, dc.replace(boxes, terrain="ripples", substeps=4), seed=0)
        env.reset(seed=0)
        assert env.bank.boxes.layout.count == int(np.ceil(BOX_ROOM * need))
        env.bank.boxes.lay(0, 40.0)  # anywhere along the terrain: no error
    finally:
        T.TERRAINS.pop("ripples", None)


def test_the_terrain_under_each_biped_is_its_piece_on_mixed_and_survives_a_state_round_trip():
    shaping = TrainingShaping(terrains={"mixed": {"terrains": ["incline", "gaps"]}})
    config = EnvConfig(terrain="mixed", episode_seconds=1.0, training=shaping)
    env = BipedVectorEnv(3, config, terrains_per_env=["mixed", "flat", "mixed"], seed=0)
    env.reset(seed=0)
    p = env.profiles[0]
    assert len(p.segments) >= 10 and {k for _, k in p.segments} == {"incline", "gaps"}
    starts = [s for s, _ in p.segments]
    middles = np.array([0.5 * (starts[1] + starts[2]), 60.0, 60.0])
    # a mixed env's piece under x, a terrain of one kind's own name
    assert env.bank.terrains_under(middles) == [p.segments[1][1], "flat",
                                                env.profiles[2].terrain_at(60.0)]
    # the bipeds start on the flat start: the first piece's
    assert env.terrains_under_roots() == [p.segments[0][1], "flat",
                                          env.profiles[2].segments[0][1]]
    state = env.get_state()
    other = BipedVectorEnv(3, config, terrains_per_env=["mixed", "flat", "mixed"], seed=7)
    other.reset(seed=7)
    assert other.profiles[0].segments != p.segments
    other.set_state(state)
    assert [q.segments for q in other.profiles] == [q.segments for q in env.profiles]
    # an older plaid's state has no pieces: its profiles are of one kind each
    del state["profile_segments"]
    other.set_state(state)
    assert [q.segments for q in other.profiles] == [(), (), ()]
