"""The authored reference walk: periodic, mirrored, within the joint limits, feet planted, and
close to normative human walking (the biomechanics literature's sagittal-plane ranges)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from plaid.motion.reference import GaitConfig, GaitTable, ReferenceGait, clip_body_kinematics
from plaid.physics.biped import BODIES, JOINTS, MIRROR, build_model, joint_index
from plaid.physics.terrain import TerrainGrid

FOOT_SPHERES = ("right_heel", "right_toe", "left_heel", "left_toe")


@pytest.fixture(scope="module")
def gait() -> ReferenceGait:
    return ReferenceGait()


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model(TerrainGrid(), substeps=4)


PHASES = np.linspace(-1.0, 2.0, 601)


def _deg(joint: str, angles: np.ndarray) -> np.ndarray:
    return np.degrees(angles[:, joint_index(joint)])


# --- periodic, mirrored, smooth ---------------------------------------------------------------


def test_periodic(gait):
    a, v = gait.joint_angles(PHASES), gait.joint_velocities(PHASES)
    assert a.shape == v.shape == (len(PHASES), len(JOINTS))
    np.testing.assert_allclose(gait.joint_angles(PHASES + 1.0), a, atol=1e-9)
    np.testing.assert_allclose(gait.joint_velocities(PHASES + 1.0), v, atol=1e-8)
    np.testing.assert_allclose(gait.joint_angles(PHASES - 3.0), a, atol=1e-9)
    np.testing.assert_allclose(gait.root_height(PHASES + 1.0), gait.root_height(PHASES), atol=1e-12)
    # a scalar phase gives one row
    np.testing.assert_allclose(gait.joint_angles(0.3), gait.joint_angles(np.array([0.3])))
    # not trivially constant
    assert np.ptp(a[:, joint_index("right_knee")]) > 0.5


def test_fit_matches_authored_keyframes(gait):
    phase = np.linspace(0.0, 1.0, 1000, endpoint=False)
    keys = gait._keyframes(phase)
    fit = gait.joint_angles(phase)
    assert np.abs(fit - keys).max() < 1e-3
    # the keyframes themselves loop
    np.testing.assert_allclose(gait._keyframes(phase + 1.0), keys, atol=1e-9)


def test_mirror_half_a_cycle_later(gait):
    a, v = gait.joint_angles(PHASES), gait.joint_velocities(PHASES)
    np.testing.assert_allclose(gait.joint_angles(PHASES + 0.5)[:, MIRROR], a, atol=1e-9)
    np.testing.assert_allclose(gait.joint_velocities(PHASES + 0.5)[:, MIRROR], v, atol=1e-8)
    # the root bobs twice per cycle: the same at p and p + 0.5
    np.testing.assert_allclose(gait.root_height(PHASES + 0.5), gait.root_height(PHASES), atol=1e-12)
    # left and right differ at a given phase (a walk, not a hop)
    r, l = joint_index("right_hip"), joint_index("left_hip")
    assert np.abs(a[:, r] - a[:, l]).max() > 0.5


def test_velocities_are_the_time_derivative_of_angles(gait):
    # one phase step is period * step seconds
    h = 1e-4
    dt = 2 * h * gait.period
    fd = (gait.joint_angles(PHASES + h) - gait.joint_angles(PHASES - h)) / dt
    v = gait.joint_velocities(PHASES)
    np.testing.assert_allclose(v, fd, atol=1e-3)
    assert np.abs(v).max() > 3.0  # the knee swings at several rad/s
    # root: height and vertical velocity
    fdz = (gait.root_height(PHASES + h) - gait.root_height(PHASES - h)) / dt
    np.testing.assert_allclose(gait.root_vertical_velocity(PHASES), fdz, atol=1e-6)
    qv = gait.qvel(PHASES)
    assert qv.shape == (len(PHASES), 14)
    np.testing.assert_allclose(qv[:, 0], 1.0)
    np.testing.assert_allclose(qv[:, 1], gait.root_vertical_velocity(PHASES))
    np.testing.assert_allclose(qv[:, 3:], v)


def test_within_joint_limits(gait, model):
    phase = np.linspace(0.0, 1.0, 1000, endpoint=False)
    a = gait.joint_angles(phase)
    for i, name in enumerate(JOINTS):
        lo, hi = model.joint(name).range
        assert a[:, i].min() >= lo and a[:, i].max() <= hi, name


def test_speed_and_cycle_period_are_normative(gait):
    assert gait.config.speed == 1.0  # the paper's target velocity
    assert gait.stride / gait.period == pytest.approx(1.0)
    assert 1.0 <= gait.period <= 1.3
    # cadence 92-120 steps per minute (two steps a cycle)
    assert 90 <= 120.0 / gait.period <= 120


def test_knee_and_hip_are_normative(gait):
    phase = np.linspace(0.0, 1.0, 1000, endpoint=False)
    a = gait.joint_angles(phase)
    duty = gait.config.duty
    swing = phase >= duty
    knee = -_deg("right_knee", a)  # flexion, positive
    assert 50.0 <= knee[swing].max() <= 70.0
    assert knee.argmax() in np.flatnonzero(swing)  # the peak is in swing
    # the knee is most extended around heel strike and toe-off, bent most in mid-swing
    assert knee[swing].max() > knee[~swing].max() + 10
    hip = _deg("right_hip", a)
    assert hip.max() >= 25.0 and hip.min() < -5.0
    assert hip.max() < 60.0 and hip.min() > -30.0
    # hip flexed at heel strike (phase 0), extended at push-off (end of stance)
    assert hip[0] > 15.0
    assert hip[np.searchsorted(phase, duty) - 1] < 0.0
    # the arms swing against the legs: right arm forward when the left leg is
    shoulder = _deg("right_shoulder", a)
    left_hip = _deg("left_hip", a)
    assert np.corrcoef(shoulder, left_hip)[0, 1] > 0.5


@pytest.mark.xfail(
    strict=True,
    reason="reference.py authors a crouched walk: the foot stays level through stance (no heel-off "
    "or toe-off) and the min-jerk swing keeps the foot 0.367 m from the hip at early/late swing, "
    "so hip_height (0.856 m, set by that reach) leaves the stance knee bent 32-47 deg (35 at mid-stance) and the "
    "ankle dorsiflexed up to 42 deg; normative walking has ~15-20 deg early-stance knee flexion, "
    "~5-10 deg at mid-stance, ankle about +-15 deg (the biomechanics literature)",
)
def test_stance_knee_and_ankle_are_normative(gait):
    phase = np.linspace(0.0, 1.0, 1000, endpoint=False)
    a = gait.joint_angles(phase)
    stance = phase < gait.config.duty
    knee = -_deg("right_knee", a)
    mid = np.abs(phase - gait.config.duty / 2) < 0.05
    assert knee[mid].min() <= 20.0  # mid-stance: nearly straight
    assert knee[stance].max() <= 30.0  # loading response: 15-20 deg
    ankle = _deg("right_ankle", a)
    assert np.abs(ankle).max() <= 25.0  # the authors' clip: 0..0.44 rad


# --- the clip on flat ground ------------------------------------------------------------------


def _sphere_paths(gait, model, phase: np.ndarray) -> dict[str, np.ndarray]:
    """World positions of the heel and toe spheres with the clip played at its speed."""
    data = mujoco.MjData(model)
    rest = model.body_pos[model.body("torso").id][2]
    assert rest == pytest.approx(0.93)
    ids = {n: model.geom(n).id for n in FOOT_SPHERES}
    out = {n: np.empty((len(phase), 3)) for n in FOOT_SPHERES}
    for k, q in enumerate(gait.qpos(phase, x0=gait.stride * phase)):
        data.qpos[:] = q
        data.qpos[1] -= rest
        mujoco.mj_kinematics(model, data)
        for n, g in ids.items():
            out[n][k] = data.geom_xpos[g]
    return out


@pytest.mark.parametrize("side, offset", [("right", 0.0), ("left", 0.5)])
def test_foot_planted_in_stance_and_clear_in_swing(gait, model, side, offset):
    duty = gait.config.duty
    # stance: [offset, offset + duty); swing: the rest of the cycle (phases continuous, so the
    # root's x grows steadily)
    stance = offset + np.linspace(0.0, duty, 200, endpoint=False)
    swing = offset + duty + np.linspace(0.0, 1.0 - duty, 200)[1:-1]
    for name in (f"{side}_heel", f"{side}_toe"):
        r = model.geom(name).size[0]
        assert r == pytest.approx(0.03)
        p = _sphere_paths(gait, model, stance)[name]
        assert np.ptp(p[:, 0]) < 0.02, name  # no sliding
        assert np.ptp(p[:, 0]) < 0.001, name  # docs/MODEL.md: "less than 1 mm"
        bottom = p[:, 2] - r
        assert np.abs(bottom).max() < 0.01, name  # on the ground, not in it or above it
        assert np.abs(bottom).max() < 0.001, name
        q = _sphere_paths(gait, model, swing)[name]
        lift = q[:, 2] - r
        assert lift.min() > -0.002, name
        u = (swing - offset - duty) / (1 - duty)
        mid = (u > 0.1) & (u < 0.9)
        assert lift[mid].min() > 0.005, name
        # the foot rises to the configured clearance and travels one stride (2.2 m/s at 1 m/s)
        assert lift.max() == pytest.approx(gait.config.clearance, abs=0.01)
        assert q[-1, 0] - q[0, 0] == pytest.approx(gait.stride, abs=0.03)


def test_double_support_at_each_end_of_stance(gait, model):
    """Duty 0.6: both feet are down for 10% of the cycle after each heel strike."""
    phase = np.linspace(0.0, 1.0, 400, endpoint=False)
    paths = _sphere_paths(gait, model, phase)
    # "down": within 0.2 mm of the ground (the swing lift 8 cm * sin^2 starts slowly, so a few
    # samples either side of each stance also count)
    down = {s: (paths[f"{s}_heel"][:, 2] - 0.03) < 2e-4 for s in ("right", "left")}
    both = down["right"] & down["left"]
    assert np.mean(both) == pytest.approx(2 * (gait.config.duty - 0.5), abs=0.04)
    assert np.all(down["right"] | down["left"])  # never both feet in the air: a walk


def test_clip_body_positions_are_relative_to_root(gait, model):
    table = clip_body_kinematics(model, gait, samples=60)
    assert table.shape == (60, len(BODIES), 4)
    rel = table[..., :2]
    np.testing.assert_allclose(rel[:, 0], 0.0, atol=1e-12)  # the torso is the root
    # the head is 0.54 m above the root when upright (lean 0, neck 0)
    np.testing.assert_allclose(rel[:, BODIES.index("head")], [[0.0, 0.54]] * 60, atol=1e-9)
    # the right foot (ankle) follows the authored ankle path
    phase = np.arange(60) / 60
    np.testing.assert_allclose(rel[:, BODIES.index("right_foot")], gait.ankle_path(phase),
                               atol=2e-3)


# --- table ------------------------------------------------------------------------------------


def test_gait_table_matches_the_clip(gait):
    table = GaitTable(gait)
    phase = np.random.default_rng(0).uniform(-2.0, 3.0, 2000)
    phase = np.concatenate([phase, [0.0, 0.5, 1.0, 0.999999, -1e-9, 1023.5 / 1024]])
    a, v, h = table.lookup(phase)
    assert a.shape == v.shape == (len(phase), len(JOINTS)) and h.shape == (len(phase),)
    np.testing.assert_allclose(a, gait.joint_angles(phase), atol=1e-4)
    np.testing.assert_allclose(v, gait.joint_velocities(phase), atol=1e-4)
    np.testing.assert_allclose(h, gait.root_height(phase), atol=1e-4)
    # exact on the table's own samples
    k = np.arange(0, 1024, 37) / 1024  # on the grid of any table of 1024 * 2^n samples
    a, v, h = table.lookup(k)
    np.testing.assert_allclose(a, gait.joint_angles(k), atol=1e-12)
    np.testing.assert_allclose(v, gait.joint_velocities(k), atol=1e-10)


def test_gait_table_accuracy_grows_with_samples(gait):
    phase = np.random.default_rng(1).uniform(0.0, 1.0, 2000)
    exact = gait.joint_angles(phase)
    errors = [np.abs(GaitTable(gait, samples=n).lookup(phase)[0] - exact).max()
              for n in (256, 1024, 4096)]
    # linear interpolation: 4x the samples, ~16x smaller error
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] / errors[1] > 8 and errors[1] / errors[2] > 8
    a, _, _ = GaitTable(gait, samples=4096).lookup(phase)
    np.testing.assert_allclose(a, exact, atol=1e-5)  # the documented accuracy


# --- config -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"duty": 0.4}, "duty"),
        ({"duty": 1.0}, "duty"),
        ({"speed": -1.0}, "speed"),
        ({"period": 0.0}, "period"),
        ({"thigh": -0.1}, "thigh"),
        ({"reach": 1.2}, "reach"),
    ],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        GaitConfig(**kwargs)


def test_config_changes_the_clip():
    fast = ReferenceGait(GaitConfig(speed=1.3, period=1.0))
    assert fast.stride == pytest.approx(1.3)
    np.testing.assert_allclose(fast.qvel(np.array([0.2]))[0, 0], 1.3)
    base = ReferenceGait()
    # a longer stride swings the hips further
    hip = joint_index("right_hip")
    phase = np.linspace(0, 1, 200, endpoint=False)
    assert np.ptp(fast.joint_angles(phase)[:, hip]) > np.ptp(base.joint_angles(phase)[:, hip])
    lean = ReferenceGait(GaitConfig(lean=0.1))
    np.testing.assert_allclose(lean.qpos(np.array([0.3]))[0, 2], 0.1)
    np.testing.assert_allclose(lean.joint_angles(np.array([0.3]))[0, joint_index("neck")], -0.1,
                               atol=1e-3)
    assert math.isfinite(lean.hip_height)
