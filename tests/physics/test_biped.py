"""The pd-biped model against the specification (the released code's pd-biped character, paper section 8.5)."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

from plaid.physics.biped import (
    BODIES,
    BODY_MIRROR,
    END_EFFECTORS,
    FALL_BODIES,
    JOINTS,
    MIRROR,
    NUM_BODIES,
    NUM_JOINTS,
    ROOT_JOINTS,
    TORQUE_LIMITS,
    BipedIndex,
    body_index,
    build_model,
    joint_index,
    load_spec,
    write_terrain,
)
from plaid.physics.terrain import TerrainGrid, TerrainProfile, generate

GRID = TerrainGrid()

#: The released character's joint limits (rad), by joint kind.
LIMITS = {
    "hip": (-0.5, 2.57),
    "knee": (-3.0, 0.0),
    "ankle": (-1.57, 1.57),
    "shoulder": (-1.2, 3.0),
    "elbow": (0.0, 2.8),
    "neck": (-0.57, 0.57),
}
#: The paper's torque limits (N m), by joint kind.
TORQUES = {"hip": 150, "knee": 125, "ankle": 100, "shoulder": 100, "elbow": 75, "neck": 50}

FEET_SPHERES = ("right_heel", "right_toe", "left_heel", "left_toe")


def _kind(joint: str) -> str:
    return joint.split("_")[-1]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model(GRID, substeps=16)


# --- structure --------------------------------------------------------------------------------


def test_joints_and_root(model):
    assert NUM_JOINTS == len(JOINTS) == 11
    assert len(set(JOINTS)) == 11
    assert model.njnt == 14 and model.nq == 14 and model.nv == 14 and model.nu == 11
    assert ROOT_JOINTS == ("root_x", "root_z", "root_pitch")
    expected = {
        "root_x": (mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
        "root_z": (mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1]),
        "root_pitch": (mujoco.mjtJoint.mjJNT_HINGE, [0, -1, 0]),
    }
    for i, name in enumerate(ROOT_JOINTS):
        j = model.joint(name)
        assert j.type[0] == expected[name][0]
        np.testing.assert_allclose(j.axis, expected[name][1])
        assert j.qposadr[0] == i and j.dofadr[0] == i
    for i, name in enumerate(JOINTS):
        j = model.joint(name)
        assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_allclose(j.axis, [0, -1, 0])  # planar: every hinge about -y
        # JOINTS is the order of qpos[3:] and qvel[3:]
        assert j.qposadr[0] == 3 + i and j.dofadr[0] == 3 + i
        assert joint_index(name) == i
    idx = BipedIndex.of(model)
    np.testing.assert_array_equal(idx.joint_qpos, np.arange(3, 14))
    np.testing.assert_array_equal(idx.joint_dof, np.arange(3, 14))
    with pytest.raises(ValueError, match="right_wrist"):
        joint_index("right_wrist")


def test_bodies_and_mass(model):
    assert NUM_BODIES == len(BODIES) == 12
    assert model.nbody == 13  # world + 12
    for i, name in enumerate(BODIES):
        assert model.body(name).id == i + 1
        assert body_index(name) == i
    with pytest.raises(ValueError, match="tail"):
        body_index("tail")
    idx = BipedIndex.of(model)
    np.testing.assert_array_equal(idx.body_ids, np.arange(1, 13))
    # the average adult: 70 kg
    assert idx.total_mass == pytest.approx(70.0, abs=0.1)
    assert model.body_subtreemass[model.body("torso").id] == pytest.approx(70.0, abs=0.1)
    assert idx.body_mass.sum() == pytest.approx(idx.total_mass)
    # left and right weigh the same
    np.testing.assert_allclose(idx.body_mass[BODY_MIRROR], idx.body_mass)
    # the trunk is the heaviest, the feet the lightest limbs (Winter's fractions)
    assert idx.body_mass.argmax() == BODIES.index("torso")
    assert idx.body_mass[BODIES.index("torso")] == pytest.approx(0.497 * 70, abs=0.1)
    np.testing.assert_array_equal(idx.end_effectors, [BODIES.index(b) for b in END_EFFECTORS])
    assert len(FALL_BODIES) == 8
    assert not any("foot" in b or "shin" in b for b in FALL_BODIES)


def test_joint_ranges_match_facts(model):
    idx = BipedIndex.of(model)
    for i, name in enumerate(JOINTS):
        j = model.joint(name)
        assert j.limited[0] == 1, name
        np.testing.assert_allclose(j.range, LIMITS[_kind(name)], atol=1e-9, err_msg=name)
        np.testing.assert_allclose(idx.joint_range[i], LIMITS[_kind(name)], atol=1e-9)
    # the root is free
    for name in ROOT_JOINTS:
        assert model.joint(name).limited[0] == 0


def test_torque_limits_match_paper(model):
    expected = np.array([TORQUES[_kind(j)] for j in JOINTS], dtype=float)
    np.testing.assert_array_equal(TORQUE_LIMITS, expected)
    np.testing.assert_array_equal(
        TORQUE_LIMITS, [50, 100, 75, 100, 75, 150, 125, 100, 150, 125, 100]
    )
    for i, name in enumerate(JOINTS):
        a = model.actuator(name)
        assert a.id == i  # actuators in JOINTS order: ctrl[i] drives JOINTS[i]
        assert a.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        assert a.trnid[0] == model.joint(name).id
        assert a.forcelimited[0] == 1
        np.testing.assert_allclose(a.forcerange, [-TORQUES[_kind(name)], TORQUES[_kind(name)]])
        np.testing.assert_allclose(a.forcerange, [-TORQUE_LIMITS[i], TORQUE_LIMITS[i]])


def test_actuators_are_pd_servos(model):
    for i, name in enumerate(JOINTS):
        a = model.actuator(name)
        kp, kv = a.gainprm[0], -a.biasprm[2]
        assert a.gaintype[0] == mujoco.mjtGain.mjGAIN_FIXED
        assert a.biastype[0] == mujoco.mjtBias.mjBIAS_AFFINE
        assert a.dyntype[0] == mujoco.mjtDyn.mjDYN_NONE
        assert kp > 0 and kv > 0, name
        # force = kp * (target - q) - kv * qdot
        assert a.biasprm[0] == 0 and a.biasprm[1] == pytest.approx(-kp)
        assert a.gear[0] == 1
        assert a.ctrllimited[0] == 1
        np.testing.assert_allclose(a.ctrlrange, LIMITS[_kind(name)], err_msg=name)


def test_pd_force_is_kp_error_minus_kv_velocity_clipped(model):
    data = mujoco.MjData(model)
    knee = joint_index("right_knee")
    a = model.actuator("right_knee")
    kp, kv = a.gainprm[0], -a.biasprm[2]
    data.qpos[3 + knee] = -0.5
    data.qvel[3 + knee] = 0.2
    data.ctrl[knee] = -0.45  # small error: not clipped
    mujoco.mj_forward(model, data)
    assert data.actuator_force[knee] == pytest.approx(kp * 0.05 - kv * 0.2)
    data.ctrl[knee] = -2.5  # big error: clipped to the knee's 125 N m
    mujoco.mj_forward(model, data)
    assert data.actuator_force[knee] == pytest.approx(-125.0)


def test_integrator_and_timestep():
    for substeps in (1, 8, 16, 20):
        m = build_model(GRID, substeps=substeps)
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        assert m.opt.timestep == pytest.approx(1.0 / (30.0 * substeps), rel=1e-12)
        np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])
    m = build_model(GRID, substeps=4, control_hz=60.0)
    assert m.opt.timestep == pytest.approx(1.0 / 240.0, rel=1e-12)
    with pytest.raises(ValueError, match="substeps"):
        build_model(GRID, substeps=0)
    with pytest.raises(ValueError, match="control_hz"):
        build_model(GRID, substeps=4, control_hz=0.0)


def test_no_self_collision_only_terrain(model):
    terrain = model.geom("terrain").id
    body_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
    assert len(body_geoms) >= 12 + 4

    def can_collide(g1: int, g2: int) -> bool:
        return bool(
            (model.geom_contype[g1] & model.geom_conaffinity[g2])
            or (model.geom_contype[g2] & model.geom_conaffinity[g1])
        )

    for g1, g2 in itertools.combinations(body_geoms, 2):
        assert not can_collide(g1, g2), (model.geom(g1).name, model.geom(g2).name)
    for g in body_geoms:
        name = model.geom(g).name
        if name in ("right_foot", "left_foot"):
            # a foot's box is drawn and weighed only; its heel and toe spheres touch the ground
            assert not can_collide(g, terrain)
        else:
            assert can_collide(g, terrain), name
    for s in FEET_SPHERES:
        g = model.geom(s)
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE and g.size[0] == pytest.approx(0.03)
    # no explicit pair or exclude overrides the bitmasks
    assert model.npair == 0


def test_no_contacts_between_overlapping_limbs(model):
    """A heel folded into the thigh and a shin into the trunk: no contact among body geoms."""
    poses = [
        {"right_hip": 0.81, "right_knee": -2.88, "right_ankle": -0.96},  # heel in thigh, torso
        {"right_hip": 2.31, "right_knee": -2.8, "right_ankle": 1.05},  # shin in torso
        {"left_hip": -0.11, "left_knee": -2.98, "left_ankle": -1.46},  # toe in torso
    ]
    # the same model with every geom colliding with every other: these poses do interpenetrate
    everything = build_model(GRID, substeps=16)
    for arr in (everything.geom_contype, everything.geom_conaffinity,
                everything.body_contype, everything.body_conaffinity):
        arr[:] = 1
    for pose in poses:
        counts = []
        for m in (everything, model):
            data = mujoco.MjData(m)
            data.qpos[1] = 2.0  # high above the ground
            for name, v in pose.items():
                data.qpos[3 + joint_index(name)] = v
            mujoco.mj_forward(m, data)
            counts.append(data.ncon)
        assert counts[0] > 0, pose
        assert counts[1] == 0, pose


# --- mirror -----------------------------------------------------------------------------------


def _swap(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


def test_mirror_swaps_left_and_right():
    np.testing.assert_array_equal(MIRROR, [0, 3, 4, 1, 2, 8, 9, 10, 5, 6, 7])
    np.testing.assert_array_equal(BODY_MIRROR, [0, 1, 4, 5, 2, 3, 9, 10, 11, 6, 7, 8])
    for i, j in enumerate(MIRROR):
        assert JOINTS[j] == _swap(JOINTS[i])
    for i, j in enumerate(BODY_MIRROR):
        assert BODIES[j] == _swap(BODIES[i])
    # involutions
    np.testing.assert_array_equal(MIRROR[MIRROR], np.arange(NUM_JOINTS))
    np.testing.assert_array_equal(BODY_MIRROR[BODY_MIRROR], np.arange(NUM_BODIES))
    angles = np.arange(NUM_JOINTS, dtype=float)
    assert angles[MIRROR][JOINTS.index("left_knee")] == JOINTS.index("right_knee")


def test_model_is_left_right_symmetric(model):
    """Mirrored joints have the same limits, gains and torques; mirrored bodies the same mass."""
    for i, j in enumerate(MIRROR):
        a, b = model.actuator(JOINTS[i]), model.actuator(JOINTS[j])
        np.testing.assert_allclose(a.gainprm, b.gainprm)
        np.testing.assert_allclose(a.biasprm, b.biasprm)
        np.testing.assert_allclose(model.joint(JOINTS[i]).range, model.joint(JOINTS[j]).range)


# --- dynamics ---------------------------------------------------------------------------------


def _zero_pose_ctrl(model) -> np.ndarray:
    lo, hi = model.actuator_ctrlrange.T
    return np.clip(np.zeros(model.nu), lo, hi)


def test_stands_for_10_seconds():
    model = build_model(TerrainGrid(), substeps=16)
    data = mujoco.MjData(model)
    idx = BipedIndex.of(model)
    torso = model.body("torso").id
    terrain = model.geom("terrain").id
    spheres = {model.geom(s).id for s in FEET_SPHERES}
    data.ctrl[:] = _zero_pose_ctrl(model)
    assert data.ctrl[joint_index("right_elbow")] == 0.0
    steps = int(round(10.0 / model.opt.timestep))
    assert steps == 4800
    lowest, worst_fall = math.inf, 0.0
    touching_at_end: set[int] = set()
    for k in range(steps):
        mujoco.mj_step(model, data)
        lowest = min(lowest, data.xpos[torso][2])
        worst_fall = max(worst_fall, float(data.sensordata[idx.fall_sensor].max()))
        if k % 100 == 0 or k == steps - 1:
            assert np.all(np.isfinite(data.qpos)), k
            # every contact is between the terrain and a heel or toe sphere
            for c in data.contact[: data.ncon]:
                assert terrain in (c.geom1, c.geom2)
                assert ({c.geom1, c.geom2} - {terrain}) <= spheres
    touching_at_end = {int(c.geom1 + c.geom2 - terrain) for c in data.contact[: data.ncon]}
    assert lowest > 0.8
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    for i, w in enumerate(data.warning):
        assert w.number == 0, mujoco.mjtWarning(i).name
    assert worst_fall == 0.0
    assert touching_at_end == spheres  # both heels and both toes on the ground
    # it stands still where it started
    assert abs(data.qpos[0]) < 0.05 and abs(data.qpos[2]) < 0.05
    assert np.abs(data.qvel).max() < 0.05


def test_fall_sensor_fires_when_lying_on_its_back(model):
    data = mujoco.MjData(model)
    idx = BipedIndex.of(model)
    rest = model.body_pos[model.body("torso").id][2]
    assert rest == pytest.approx(0.93)
    data.qpos[2] = math.pi / 2  # leaning back, flat
    data.qpos[1] = 0.25 - rest  # root 25 cm above the ground: the back is 15 cm above it
    mujoco.mj_forward(model, data)
    torso_sensor = idx.fall_sensor[FALL_BODIES.index("torso")]
    assert data.sensordata[idx.fall_sensor].max() == 0  # not touching yet
    fired_at = None
    for k in range(int(round(1.0 / model.opt.timestep))):
        mujoco.mj_step(model, data)
        if data.sensordata[torso_sensor] > 0:
            fired_at = (k + 1) * model.opt.timestep
            break
    assert fired_at is not None
    # free fall of 15 cm takes 0.17 s
    assert fired_at < 0.5


def test_fall_sensor_ignores_feet_and_names_bodies(model):
    """Each FALL_BODIES sensor watches its own body: a sensor for the head fires on a head contact."""
    idx = BipedIndex.of(model)
    for i, body in enumerate(FALL_BODIES):
        s = model.sensor(f"fall_{body}")
        assert s.adr[0] == idx.fall_sensor[i]
        assert s.objid[0] == model.body(body).id
    data = mujoco.MjData(model)
    rest = model.body_pos[model.body("torso").id][2]
    # head down: the head (top at 0.54 + 0.16 + 0.11 = 0.81 m above the root) just in the ground
    data.qpos[2] = math.pi
    data.qpos[1] = 0.80 - rest
    mujoco.mj_forward(model, data)
    fired = data.sensordata[idx.fall_sensor] > 0
    assert fired[FALL_BODIES.index("head")]
    assert not fired[FALL_BODIES.index("right_thigh")]


# --- terrain in MuJoCo ------------------------------------------------------------------------


def _ray_heights(model, xs: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[1] = 500.0  # the biped far out of the way
    mujoco.mj_forward(model, data)
    terrain = model.geom("terrain").id
    out = np.empty(len(xs))
    geomid = np.zeros(1, dtype=np.int32)
    for i, x in enumerate(xs):
        top = 100.0
        dist = mujoco.mj_ray(model, data, np.array([x, 0.0, top]), np.array([0.0, 0.0, -1.0]),
                             None, 1, -1, geomid)
        assert dist >= 0 and geomid[0] == terrain, x
        out[i] = top - dist
    return out


@pytest.mark.parametrize("kind", ["steps", "slopes", "gaps"])
def test_write_terrain_matches_profile_heights(kind):
    model = build_model(GRID, substeps=4)
    profile = generate(kind, np.random.default_rng(11), GRID)
    # the model starts flat
    xs0 = np.array([-4.0, 0.0, 3.3, 50.0])
    np.testing.assert_allclose(_ray_heights(model, xs0), 0.0, atol=1e-3)
    write_terrain(model, profile)
    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(GRID.flat_start, 20.0, 16), [-4.9, 1.0, 80.3, 159.9]])
    if kind in ("steps", "gaps"):
        # between the two samples of a jump the surface is the straight line joining them
        jumps = np.flatnonzero(np.abs(np.diff(profile.heights)) > 0.01)[:4]
        xs = np.concatenate([xs, GRID.x[jumps] + 0.5 * GRID.dx, GRID.x[jumps] + 0.2 * GRID.dx])
    hits = _ray_heights(model, xs)
    np.testing.assert_allclose(hits, profile.height_at(xs), atol=1e-3)
    assert np.ptp(profile.height_at(xs)) > 0.1  # a real test: the heights vary


def test_write_terrain_replaces_previous_and_both_rows():
    model = build_model(GRID, substeps=4)
    write_terrain(model, generate("incline", np.random.default_rng(0), GRID))
    steps = generate("steps", np.random.default_rng(1), GRID)
    write_terrain(model, steps)
    xs = np.linspace(2.5, 12.0, 20)
    np.testing.assert_allclose(_ray_heights(model, xs), steps.height_at(xs), atol=1e-3)
    n = GRID.num_points
    np.testing.assert_array_equal(model.hfield_data[:n], model.hfield_data[n : 2 * n])


def test_write_terrain_rejects_a_different_grid():
    model = build_model(GRID, substeps=4)
    other = TerrainGrid(length=50.0)
    with pytest.raises(ValueError):
        write_terrain(model, TerrainProfile.flat(other))
    with pytest.raises(ValueError):
        write_terrain(model, TerrainProfile.flat(TerrainGrid(dx=0.05)))


def test_height_field_spans_the_grid(model):
    hid = model.geom("terrain").dataid[0]
    assert model.hfield_ncol[hid] == GRID.num_points and model.hfield_nrow[hid] == 2
    sx, sy, sz, base = model.hfield_size[hid]
    assert sz == pytest.approx(GRID.z_max - GRID.z_min)
    assert 2 * sx == pytest.approx(GRID.behind + GRID.length)
    pos = model.geom("terrain").pos
    assert pos[0] - sx == pytest.approx(GRID.x_min)
    assert pos[0] + sx == pytest.approx(GRID.length)
    assert pos[2] == pytest.approx(GRID.z_min)
    assert load_spec().hfields[0].name == "terrain"
