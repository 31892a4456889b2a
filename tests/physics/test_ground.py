"""The ground as boxes: the profile's straight pieces, laid where the biped is, collided as a
model compiled with the boxes there collides."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from plaid.physics import ground as G
from plaid.physics.biped import FALL_BODIES, BipedIndex, build_model, load_spec, write_terrain
from plaid.physics.terrain import PAPER_TERRAINS, TerrainGrid, TerrainProfile, generate

GRID = TerrainGrid()
PARK = GRID.z_min - 10.0


@pytest.fixture()
def model() -> mujoco.MjModel:
    return build_model(GRID, substeps=4, ground="boxes", ground_boxes=72)


def _step_and_ramp(x: np.ndarray) -> np.ndarray:
    """Flat, a 20 cm step up one sample after x = 3, flat, then a 0.3 gradient from x = 6."""
    return np.where(x > 3, 0.2, 0.0) + np.where(x > 6, (x - 6) * 0.3, 0.0)


def _ray_heights(model, xs: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[1] = 500.0  # the biped far out of the way
    mujoco.mj_forward(model, data)
    out = np.empty(len(xs))
    geomid = np.zeros(1, dtype=np.int32)
    for i, x in enumerate(xs):
        dist = mujoco.mj_ray(model, data, np.array([x, 0.0, 100.0]), np.array([0.0, 0.0, -1.0]),
                             None, 1, -1, geomid)
        assert dist >= 0 and model.geom_bodyid[geomid[0]] == 0, x
        out[i] = 100.0 - dist
    return out


# --- the polyline and its window --------------------------------------------------------------


def test_polyline_keeps_the_ends_and_every_bend():
    x = np.arange(0.0, 10.0 + 1e-9, 0.025)
    px, pz = G.polyline(x, _step_and_ramp(x))
    np.testing.assert_allclose(px, [0.0, 3.0, 3.025, 6.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(pz, [0.0, 0.0, 0.2, 0.2, 1.4], atol=1e-12)


@pytest.mark.parametrize("kind", PAPER_TERRAINS)
def test_the_polyline_is_the_profile(kind):
    profile = generate(kind, np.random.default_rng(3), GRID)
    px, pz = G.polyline(GRID.x, profile.heights)
    assert len(px) < GRID.num_points
    np.testing.assert_allclose(np.interp(GRID.x, px, pz), profile.heights, atol=1e-9)


def test_a_window_holds_every_piece_that_reaches_into_it():
    px, pz = np.array([0.0, 3.0, 3.025, 6.0, 10.0]), np.array([0.0, 0.0, 0.2, 0.2, 1.4])
    x0, z0, x1, z1 = G.window(px, pz, centre=4.0, half_window=1.5)  # 2.5 .. 5.5
    np.testing.assert_array_equal(x0, [0.0, 3.0, 3.025])
    np.testing.assert_array_equal(x1, [3.0, 3.025, 6.0])
    np.testing.assert_array_equal(z1, [0.0, 0.2, 0.2])
    x0, _, x1, _ = G.window(px, pz, centre=8.0, half_window=0.5)  # inside the last piece
    np.testing.assert_array_equal(x0, [6.0])
    np.testing.assert_array_equal(x1, [10.0])
    x0, _, x1, _ = G.window(px, pz, centre=-9.0, half_window=1.0)  # before the profile
    np.testing.assert_array_equal(x0, [0.0])


# --- laying the boxes -----------------------------------------------------------------------


def test_a_boxes_model_starts_on_flat_ground_and_has_no_height_field(model):
    assert model.nhfield == 0
    np.testing.assert_allclose(_ray_heights(model, np.array([-4.9, 0.0, 3.3, 80.0, 159.9])), 0.0,
                               atol=1e-9)
    with pytest.raises(ValueError, match="boxes"):
        write_terrain(model, TerrainProfile.flat(GRID))
    with pytest.raises(ValueError, match="ground must be one of heightfield, boxes"):
        build_model(GRID, substeps=4, ground="plane")


@pytest.mark.parametrize("kind", ["steps", "slopes", "gaps", "mixed"])
def test_the_laid_boxes_are_the_profile_around_the_centre(model, kind):
    profile = generate(kind, np.random.default_rng(11), GRID)
    layout = G.BoxLayout.of(model, PARK)
    px, pz = G.polyline(GRID.x, profile.heights)
    centre = 20.0
    laid = G.lay_boxes(model, layout, px, pz, centre, half_window=3.0)
    assert 1 <= laid <= 72
    # off the corners (a ray down a valley's corner passes between its two boxes' ends, under
    # the surface, which no foot sphere can)
    xs = np.concatenate([np.linspace(centre - 2.99, centre + 2.99, 41) + 0.0037,
                         GRID.x[np.abs(GRID.x - centre) < 2.9][::7] + 0.5 * GRID.dx])
    np.testing.assert_allclose(_ray_heights(model, xs), profile.height_at(xs), atol=1e-9)
    assert np.ptp(profile.height_at(xs)) > 0.05  # a real test: the heights vary
    # the unused boxes lie far below any terrain
    assert (model.geom_pos[layout.boxes][laid:, 2] == PARK).all()


@pytest.mark.parametrize("kind", ["slopes", "gaps"])
def test_boxes_from_the_terrains_kept_pieces_are_those_of_its_window_to_the_bit(kind):
    """A relay from the terrain's :func:`box_pieces`, computed once for the whole polyline,
    writes the numbers a relay computing its window's pieces writes (sign bits too), and its
    parked boxes are level boxes of (0.5, 0.5, 0.5) half sizes under the centre."""
    profile = generate(kind, np.random.default_rng(4), GRID)
    px, pz = G.polyline(GRID.x, profile.heights)
    pieces = G.box_pieces(px, pz)
    assert pieces.count == len(px) - 1
    kept, fresh = (build_model(GRID, substeps=4, ground="boxes", ground_boxes=72)
                   for _ in range(2))
    layout = G.BoxLayout.of(kept, PARK)
    for centre in (-5.0, 0.3, 17.2, 80.0, 159.9):
        n = G.lay_boxes(kept, layout, px, pz, centre, 3.0, pieces)
        assert G.lay_boxes(fresh, layout, px, pz, centre, 3.0) == n
        for name in ("geom_size", "geom_pos", "geom_quat", "geom_aabb", "geom_rbound",
                     "bvh_aabb"):
            a, b = getattr(kept, name), getattr(fresh, name)
            assert np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b)), name
        parked = slice(layout.boxes.start + n, layout.boxes.stop)
        np.testing.assert_array_equal(kept.geom_size[parked], 0.5)
        np.testing.assert_array_equal(kept.geom_pos[parked], [[centre, 0.0, PARK]] * (72 - n))
        np.testing.assert_array_equal(kept.geom_quat[parked], [[1.0, 0.0, 0.0, 0.0]] * (72 - n))
        np.testing.assert_array_equal(kept.geom_rbound[parked], math.sqrt(0.75))


def test_too_many_pieces_for_the_boxes_is_an_error_that_says_what_to_raise():
    model = build_model(GRID, substeps=4, ground="boxes", ground_boxes=8)
    slopes = generate("slopes", np.random.default_rng(0), GRID)  # a piece every 10 cm
    px, pz = G.polyline(GRID.x, slopes.heights)
    with pytest.raises(ValueError, match=r"ground_boxes to \d+"):
        G.lay_boxes(model, G.BoxLayout.of(model, PARK), px, pz, 30.0, 3.0)


def test_pieces_needed_is_the_most_pieces_any_window_reaches():
    px = np.arange(11.0)  # ten pieces of 1 m
    # a window of 6 m whose edges are inside pieces reaches seven: [0.5, 6.5] those from 0 to 7
    assert G.pieces_needed(px, 3.0) == 7
    assert G.pieces_needed(px, 0.25) == 1 + 1  # a window across a corner reaches two
    assert G.pieces_needed(np.array([0.0, 100.0]), 3.0) == 1


def _compiled_with_boxes_of(model: mujoco.MjModel, layout: G.BoxLayout) -> mujoco.MjModel:
    """The boxes model as MuJoCo compiles it with every box where ``model`` has it."""
    spec = load_spec()
    spec.delete(spec.geom("terrain"))
    spec.delete(spec.hfields[0])
    G.add_boxes(spec, layout.count, GRID.x_min, GRID.behind + GRID.length, [1, 1, 1, 1])
    for k, g in enumerate(range(layout.boxes.start, layout.boxes.stop)):
        box = spec.geom(G.BOX_NAME.format(k))
        box.pos, box.quat, box.size = model.geom_pos[g], model.geom_quat[g], model.geom_size[g]
    spec.option.timestep = model.opt.timestep
    return spec.compile()


@pytest.mark.parametrize("kind", ["steps", "gaps", "mixed"])
def test_moved_boxes_collide_as_boxes_compiled_there(model, kind):
    layout = G.BoxLayout.of(model, PARK)
    profile = generate(kind, np.random.default_rng(5), GRID)
    px, pz = G.polyline(GRID.x, profile.heights)
    centre = 12.0
    G.lay_boxes(model, layout, px, pz, centre, half_window=3.0)
    ref = _compiled_with_boxes_of(model, layout)
    # the tree's bounds of every box and of the whole ground are those MuJoCo computes
    def leaves(m):  # geom -> its leaf's bounds
        return {int(g): m.bvh_aabb[n] for n, g in enumerate(m.bvh_nodeid[: m.body_bvhnum[0]])
                if g >= 0}

    mine, compiled = leaves(model), leaves(ref)
    assert mine.keys() == compiled.keys() == set(range(layout.boxes.start, layout.boxes.stop))
    for g in mine:
        np.testing.assert_allclose(mine[g], compiled[g], atol=1e-12)
    np.testing.assert_allclose(model.bvh_aabb[0], ref.bvh_aabb[0], atol=1e-12)
    # and every contact, in 100 random poses near the ground
    rng = np.random.default_rng(0)
    touching = 0
    for _ in range(100):
        qpos = model.qpos0.copy()
        qpos[0] = rng.uniform(centre - 1.0, centre + 1.0)
        qpos[1] = profile.height_at(qpos[0]) + rng.uniform(-0.9, 0.3)
        qpos[2] = rng.uniform(-1.6, 1.6)
        qpos[3:] += rng.uniform(-0.5, 0.5, 11)
        contacts = []
        for m in (model, ref):
            data = mujoco.MjData(m)
            data.qpos[:] = qpos
            mujoco.mj_forward(m, data)
            contacts.append(sorted((int(c.geom[0]), int(c.geom[1]), round(float(c.dist), 9),
                                    *np.round(c.pos, 9)) for c in data.contact))
        assert contacts[0] == contacts[1]
        touching += bool(contacts[0])
    assert touching > 50  # most poses touch the ground


def test_the_fall_sensor_fires_on_boxes(model):
    data = mujoco.MjData(model)
    idx = BipedIndex.of(model)
    data.qpos[2] = math.pi / 2  # lying on its back, 15 cm above the ground
    data.qpos[1] = 0.25 - 0.93
    for _ in range(int(0.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert data.sensordata[idx.fall_sensor[FALL_BODIES.index("torso")]] > 0


def test_box_grounds_follow_only_the_bipeds_near_their_windows_end():
    models = [build_model(GRID, substeps=4, ground="boxes", ground_boxes=72) for _ in range(3)]
    grounds = G.BoxGrounds(models, PARK, half_window=3.0)
    steps = generate("steps", np.random.default_rng(2), GRID)
    for i in range(3):
        grounds.set_profile(i, GRID.x, steps.heights, 0.0)
    assert not grounds.follow(np.array([0.5, -0.9, 1.0]))  # within 3 - 2 = 1 m of the centre
    assert grounds.follow(np.array([0.5, 1.2, -1.5]))
    np.testing.assert_array_equal(grounds.centres, [0.0, 1.2, -1.5])
    xs = np.array([2.8, 3.6, 4.1])  # near env 1's new window's end, out of env 0's
    np.testing.assert_allclose(_ray_heights(models[1], xs), steps.height_at(xs), atol=1e-9)
    with pytest.raises(ValueError, match="half_window"):
        G.BoxGrounds(models, PARK, half_window=G.REACH)


def test_no_pose_reaches_past_reach_less_a_step_of_the_root(model):
    # any pitch and joint angles: every colliding geom (its bounding sphere) within 1.2 m of the
    # root along x, so 2 m leaves 0.8 m for the root to move in a control step (about 0.05 m)
    index = BipedIndex.of(model)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    body = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and model.geom_contype[g]]
    reach = 0.0
    for _ in range(2000):
        data.qpos[:] = 0.0
        data.qpos[2] = rng.uniform(-math.pi, math.pi)
        data.qpos[index.joint_qpos] = rng.uniform(*index.joint_range.T)
        mujoco.mj_kinematics(model, data)
        reach = max(reach, float((np.abs(data.geom_xpos[body, 0] - data.xpos[1, 0])
                                  + model.geom_rbound[body]).max()))
    assert 1.0 < reach < G.REACH - 0.5
