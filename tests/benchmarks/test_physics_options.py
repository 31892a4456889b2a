"""benchmarks/physics_options.py: its variants step what they say, compared on the same states."""

import mujoco
import numpy as np
import pytest

from plaid.envs.config import EnvConfig
from plaid.physics.biped import build_model


@pytest.fixture(scope="module")
def bench(benchmark_script):
    return benchmark_script("physics_options")


@pytest.fixture(scope="module")
def recorded(bench):
    return bench.record(EnvConfig(), None, episodes=2, steps=40, seed=0)


def test_the_states_are_kept_every_third_step_after_the_first_30(bench, recorded):
    models, states, ctrls = recorded
    assert len(models) == 2 * 6  # two episodes of each of the six tasks
    assert states.shape[:2] == ctrls.shape[:2] == (4, 12)  # steps 30, 33, 36, 39
    assert not np.array_equal(states[0], states[1])


def test_options_change_a_copy_only(bench, recorded):
    model = recorded[0][0]
    changed = bench.with_options(model, {"tolerance": 1e-4,
                                         "disableflags": mujoco.mjtDisableBit.mjDSBL_SENSOR})
    assert changed.opt.tolerance == 1e-4 and model.opt.tolerance == 1e-8
    assert changed.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR


def test_the_default_against_itself_differs_by_nothing_and_no_contacts_by_something(bench,
                                                                                    recorded):
    models, states, ctrls = recorded
    variants = {name: bench.Variant([bench.with_options(m, o) for m in models], 1, 16)
                for name, o in [("default", {}), ("again", {}),
                                ("no_contact", bench.SOLVER_VARIANTS["no_contact"])]}
    out = bench.compare(variants, states, ctrls, rounds=1, nq=models[0].nq)
    assert out["default"]["speed"] == 1.0
    assert out["again"]["max_dq"] == out["again"]["max_dv"] == 0.0
    assert out["again"]["contacts"] == out["default"]["contacts"] > 0
    assert out["no_contact"]["contacts"] == 0 and out["no_contact"]["max_dq"] > 0


@pytest.mark.parametrize("kind", ["plane", "boxes_64", "hfield_dx_x2"])
def test_every_ground_holds_the_standing_biped_where_the_height_field_does(bench, kind):
    grid, dt = EnvConfig().grid, 1 / 480
    ground = bench.ground_variant(kind, grid, dt)
    assert ground.opt.timestep == dt
    field = build_model(grid, substeps=16)
    ends = []
    for model in (field, ground):
        data = mujoco.MjData(model)
        for _ in range(480):  # 1 s standing, the joints held at their default targets
            mujoco.mj_step(model, data)
        assert data.ncon >= 4  # heels and toes
        ends.append(data.qpos.copy())
    # the root as high as on the height field (within 2 mm: the ground is at z = 0 in both),
    # and still upright; how far it sways differs, as its contacts do
    assert ends[1][1] == pytest.approx(ends[0][1], abs=0.002)
    assert abs(ends[1][2]) < 0.05 and abs(ends[0][2]) < 0.05
