"""The locomotion measures by hand on constructed episodes, then in the real evaluator."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from plaid.envs.config import EnvConfig
from plaid.task.levels import CurriculumConfig
from plaid.task.shaping import TrainingShaping
from plaid.train.evaluate import Evaluator, better, locomotion_measures, wilson_interval

EVAL_ENV = EnvConfig(episode_seconds=15.0, action_mode="residual")


def zeros(obs: np.ndarray) -> np.ndarray:
    return np.zeros((obs.shape[0], 11))


def collapse(obs: np.ndarray) -> np.ndarray:
    return np.ones((obs.shape[0], 11))


def test_success_distance_and_speed_of_constructed_episodes_by_hand():
    # 100 s episodes at 1 m/s: success needs 80 m without a fall
    m = locomotion_measures(
        fell=[False, False, True, False, False],
        distance=[85.0, 79.9, 90.0, 120.0, 2.0],     # made it; 10 cm short; fell; fast; stalled
        upright_seconds=[100.0, 100.0, 50.0, 80.0, 100.0],  # the fourth ran off the terrain
        episode_seconds=100.0, target_speed=1.0)
    assert m["successes"] == [True, False, False, True, False]
    assert m["falls"] == [False, False, True, False, False]
    assert m["success"] == pytest.approx(0.4)
    assert m["fall_rate"] == pytest.approx(0.2)
    assert m["distance"] == pytest.approx((85 + 79.9 + 90 + 120 + 2) / 5)
    assert m["speed"] == pytest.approx((0.85 + 0.799 + 1.8 + 1.5 + 0.02) / 5)
    assert m["distances"] == [85.0, 79.9, 90.0, 120.0, 2.0]


def test_success_fraction_and_target_speed_set_the_distance_to_cover():
    kw = dict(fell=[False, False], distance=[50.0, 99.0], upright_seconds=[100.0, 100.0],
              episode_seconds=100.0)
    assert locomotion_measures(**kw, target_speed=1.0, success_fraction=0.5)["success"] == 1.0
    assert locomotion_measures(**kw, target_speed=1.5, success_fraction=0.8)["success"] == 0.0
    assert locomotion_measures(**kw, target_speed=1.0, success_fraction=0.99)["success"] == 0.5


def test_standing_still_never_succeeds_whatever_its_score():
    # marking time for the whole episode: upright, no fall, 2 m walked
    m = locomotion_measures([False] * 10, [2.0] * 10, [100.0] * 10, 100.0, 1.0)
    assert m["success"] == 0.0 and m["fall_rate"] == 0.0
    assert better((0.1, 0.2), (0.0, 0.82))  # any success beats the best score earned standing


def test_wilson_interval_by_hand():
    # 5 of 10: centre 0.5, half width 1.96 sqrt(0.025 + 0.009604) / 1.38416 = 0.26341
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.23659, abs=1e-5) and hi == pytest.approx(0.76341, abs=1e-5)
    # 0 of 10: [0, 2 x 0.19208 / 1.38416]
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.27754, abs=1e-5)
    assert wilson_interval(30, 30)[1] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(0, 0)


def test_the_evaluator_reports_success_from_its_own_episodes():
    result = Evaluator(EVAL_ENV, "flat", 3, 1.0, seed=11, num_threads=1,
                       success_fraction=0.3)(zeros)
    short = [d < 0.3 for d in result["distances"]]  # by the rule, from the episodes' numbers
    assert len(result["successes"]) == 3
    assert result["success"] == pytest.approx(np.mean(result["successes"]))
    assert result["fall_rate"] == 0.0  # the reference pose holds for a second
    assert result["successes"] == [not s for s in short]
    lo, hi = result["success_ci"]
    assert lo <= result["success"] <= hi
    falls = Evaluator(EVAL_ENV, "flat", 2, 10.0, seed=3, num_threads=1)(collapse)
    assert falls["success"] == 0.0 and falls["fall_rate"] == 1.0
    assert falls["fall_rate_ci"][0] > 0.3


def test_the_evaluator_uses_the_full_ranges_and_no_stall_termination():
    # trained with a curriculum at level 0 and a stall rule no biped can meet...
    trained = dataclasses.replace(EVAL_ENV, training=TrainingShaping(
        stall_seconds=0.5, stall_distance=50.0,
        curriculum=CurriculumConfig(enabled=True, start=0.0)))
    evaluator = Evaluator(trained, "incline", 2, 1.0, seed=4, num_threads=1)
    # ...it is measured on the paper's 20-25 degree inclines, and nothing stalls
    assert evaluator.env.levels.tolist() == [1.0, 1.0]
    assert evaluator.env.config.training == TrainingShaping()
    result = evaluator(zeros)
    assert result["fall_rate"] == 0.0 and result["seconds"] == pytest.approx(1.0)


def test_bad_success_fraction_is_rejected():
    with pytest.raises(ValueError, match="success_fraction"):
        Evaluator(EVAL_ENV, "flat", 1, 1.0, success_fraction=1.5)


def test_several_tasks_in_one_pass_give_the_numbers_of_each_task_alone():
    tasks = ("flat", "steps", "gaps")
    together = Evaluator(EVAL_ENV, tasks, 3, 2.0, seed=21, num_threads=1).evaluate(wobble)
    assert list(together) == list(tasks)
    for task in tasks:
        alone = Evaluator(EVAL_ENV, task, 3, 2.0, seed=21, num_threads=1)(wobble)
        assert together[task] == alone, task
    assert together["steps"]["scores"] != together["gaps"]["scores"]


def wobble(obs: np.ndarray) -> np.ndarray:  # depends on the observation, so on the terrain
    return 0.3 * np.tanh(obs[:, 54:65] * 5.0) + 0.1 * np.sin(obs[:, 49:50] * 6.0)


def sway(obs: np.ndarray) -> np.ndarray:  # another policy
    return 0.2 * np.cos(obs[:, 54:65] * 3.0)


def test_blocks_of_several_policies_in_one_pass_give_each_blocks_numbers_alone():
    # two policies, flat scored twice (2 and 3 episodes): each block is an evaluator alone
    blocks = [("flat", 2, wobble), ("steps", 2, wobble), ("flat", 3, sway), ("gaps", 1, sway)]
    joint = Evaluator(EVAL_ENV, [t for t, _, _ in blocks], [c for _, c, _ in blocks], 2.0,
                      seed=21, num_threads=1)
    assert joint.env.num_envs == 8
    assert [(b.start, b.stop) for b in joint.blocks] == [(0, 2), (2, 4), (4, 7), (7, 8)]
    results = joint.evaluate_blocks([p for _, _, p in blocks])
    for (task, count, policy), result in zip(blocks, results):
        alone = Evaluator(EVAL_ENV, task, count, 2.0, seed=21, num_threads=1)(policy)
        assert result == alone, (task, count)
    # the same terrains: the first two flat episodes of sway's block are wobble's two
    assert results[0]["episodes"] == 2 and results[2]["episodes"] == 3
    assert results[0]["scores"] != results[2]["scores"][:2]  # other policy, same terrains
    with pytest.raises(ValueError, match="one policy per block"):
        joint.evaluate_blocks([wobble])
    with pytest.raises(ValueError, match="evaluate_blocks"):
        joint.evaluate(wobble)


def test_bad_blocks_are_rejected_with_what_is_allowed():
    with pytest.raises(ValueError, match="one count or one per task"):
        Evaluator(EVAL_ENV, ("flat", "steps"), [2], 1.0)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        Evaluator(EVAL_ENV, ("flat", "steps"), [2, 0], 1.0)
    with pytest.raises(ValueError, match="distinct"):
        Evaluator(EVAL_ENV, ("flat", "flat"), 2, 1.0)


def test_the_trainings_own_terrain_params_apply_to_its_task_only():
    steep = dataclasses.replace(EVAL_ENV, terrain="incline",
                                terrain_params={"angle_deg": [30.0, 30.0]})
    ev = Evaluator(steep, ("incline", "steps"), 1, 0.5, seed=2, num_threads=1)
    ev.env.reset(seed=2)
    incline, steps = ev.env.profiles
    rise = np.degrees(np.arctan(np.diff(incline.heights)[-1] / incline.grid.dx))
    assert rise == pytest.approx(30.0)
    assert steps.terrain == "steps"
    with pytest.raises(ValueError, match="evaluate"):
        ev(zeros)
