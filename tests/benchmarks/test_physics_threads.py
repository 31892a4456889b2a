"""benchmarks/physics_threads.py: every way it times steps the same physics."""

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bench(benchmark_script):
    return benchmark_script("physics_threads")


def test_the_recorded_controls_are_the_ones_each_state_was_stepped_with(bench):
    models, states, ctrls = bench.record_states(4, 3, seed=0)
    assert len(models) == 4 and states.shape[:2] == (3, 4) and ctrls.shape == (3, 4, 11)
    assert not np.array_equal(states[0], states[1])  # the bipeds moved
    assert not np.array_equal(ctrls[0], ctrls[1])  # random actions, so new targets each step


def test_split_batches_from_two_python_threads_step_what_one_batch_does(bench):
    models, states, ctrls = bench.record_states(4, 2, seed=1)
    one = bench.Stepper(models, 1, 2, substeps=4)
    two = bench.Stepper(models, 2, 1, substeps=4)
    for stepper in (one, two):
        assert stepper.timed_step(states[1], ctrls[1]) > 0.0
    after_one = one.batches[0].state
    after_two = np.concatenate([b.state for b in two.batches])
    np.testing.assert_array_equal(after_one, after_two)
    assert not np.array_equal(after_one, states[1])  # it stepped
    assert two.parts == [slice(0, 2), slice(2, 4)]
