"""The batch physics' named queries against MuJoCo's own functions on the same state."""

import mujoco
import numpy as np
import pytest

from plaid.physics.batch import BatchPhysics
from plaid.physics.biped import BODIES, JOINTS, TORQUE_LIMITS, build_model
from plaid.physics.terrain import TerrainGrid

GRID = TerrainGrid(length=10.0, flat_start=1.0)


@pytest.fixture
def physics():
    p = BatchPhysics(build_model(GRID, substeps=4), 3, num_threads=1)
    p.reset(np.arange(3))
    p.qvel[:, 0] = [0.0, 0.5, 1.0]  # the root slides forward at different speeds
    p.ctrl[:] = 0.0
    p.start_warning_counts()
    assert not p.step(2).any()
    return p


def test_named_queries_match_mujoco(physics):
    pos, origin_vel, com_vel = physics.body_kinematics()
    assert pos.shape == origin_vel.shape == com_vel.shape == (3, len(BODIES), 2)
    for i in range(3):
        model, data = physics.batch.get_model(i), physics.batch.get_data(i)
        # the forces of the last substep, before mj_forward recomputes them for this state
        np.testing.assert_allclose(physics.torque_fraction()[i],
                                   data.actuator_force / TORQUE_LIMITS, atol=1e-12)
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        torso = model.body("torso").id
        np.testing.assert_allclose(physics.com_forward_velocity(com_vel)[i],
                                   data.subtree_linvel[torso][0], atol=1e-9)
        np.testing.assert_allclose(pos[i, 0], data.xpos[torso][[0, 2]], atol=1e-12)
        for k, geom in enumerate(("right_heel", "right_toe", "left_heel", "left_toe")):
            np.testing.assert_allclose(physics.sole_points()[i, k],
                                       data.geom_xpos[model.geom(geom).id][[0, 2]], atol=1e-12)
        knee = model.joint("left_knee")
        assert physics.joint_angles()[i, JOINTS.index("left_knee")] == data.qpos[knee.qposadr[0]]
    assert physics.root_x()[2] > physics.root_x()[1] > physics.root_x()[0]
    assert not physics.fallen().any()


def test_a_biped_lying_on_the_ground_has_fallen(physics):
    physics.qpos[1, 1] = -physics.rest_height + 0.05  # the torso at 5 cm above the ground
    physics.qpos[1, 2] = np.pi / 2  # lying on its back
    physics.step(1)
    assert physics.fallen().tolist() == [False, True, False]


def test_a_failure_is_reported_and_made_finite(physics):
    physics.qvel[0, 3] = np.nan
    physics.qvel[2, 5] = 1e6  # above max_joint_speed
    failed = physics.step(1)
    assert failed.tolist() == [True, False, True]
    assert np.isfinite(physics.qpos).all() and np.isfinite(physics.qvel).all()


def test_stepping_some_envs_leaves_the_others_as_they_were(physics):
    before = physics.state.copy()
    alone = BatchPhysics(build_model(GRID, substeps=4), 1, num_threads=1)
    alone.reset(np.arange(1))
    alone.state[:] = before[1:2]
    alone.ctrl[:] = physics.ctrl[1:2]
    alone.forward()
    alone.start_warning_counts()
    failed = physics.step(3, np.array([1]))
    assert not failed.any() and not alone.step(3).any()
    np.testing.assert_array_equal(physics.state[[0, 2]], before[[0, 2]])
    np.testing.assert_array_equal(physics.state[1], alone.state[0])  # as if alone
    assert not np.array_equal(physics.state[1], before[1])
