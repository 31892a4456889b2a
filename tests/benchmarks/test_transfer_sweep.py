"""benchmarks/transfer_sweep.py: variants parsed as written, and the learned criterion by hand."""

import argparse

import pytest


@pytest.fixture(scope="module")
def sweep(benchmark_script):
    return benchmark_script("transfer_sweep")


def test_variants_parse_into_a_name_and_overrides(sweep):
    assert sweep.parse_variant("base:") == ("base", [])
    assert sweep.parse_variant("fast:ppo.lr=1e-3,num_envs=128") == \
        ("fast", ["ppo.lr=1e-3", "num_envs=128"])
    for bad in ("noname", ":ppo.lr=1"):
        with pytest.raises(argparse.ArgumentTypeError, match="NAME:key=value"):
            sweep.parse_variant(bad)


def test_learned_needs_few_falls_and_success_or_distance(sweep):
    by_success = argparse.Namespace(success=0.9, falls=0.1, distance=None)
    by_distance = argparse.Namespace(success=0.9, falls=0.1, distance=60.0)
    point = {"success": 0.9, "fall_rate": 0.1, "distance": 59.9}
    assert sweep.met(point, by_success) and not sweep.met(point, by_distance)
    assert sweep.met({**point, "distance": 60.0, "success": 0.0}, by_distance)
    assert not sweep.met({**point, "fall_rate": 0.2}, by_success)
    assert not sweep.met({**point, "success": 0.8}, by_success)


def test_late_success_averages_the_evaluations_from_a_step_on(sweep):
    curve = [{"steps": 100, "success": 0.0}, {"steps": 200, "success": 0.8},
             {"steps": 300, "success": 0.9}]
    assert sweep.late_success(curve, 200) == pytest.approx(0.85)
    assert sweep.late_success(curve, 0) == pytest.approx(1.7 / 3, abs=1e-4)
    assert sweep.late_success(curve, 301) is None
