"""The best checkpoint's rule and the stopping rules (``plaid.train.selection``), on sequences
of evaluations worked out by hand."""

from __future__ import annotations

import math

import pytest

from plaid.train import evaluate
from plaid.train.config import TrainConfig
from plaid.train.selection import StopRule, better


def run(rule: StopRule, evaluations: list[list[float]]) -> list[tuple[list[float], bool]]:
    """The window and the verdict after each evaluation: its success first, then its repeats'
    (as many as the rule asks; the rest are never run)."""
    recent, out = [], []
    for successes in evaluations:
        recent = rule.after(recent, successes[0])
        assert rule.repeats(successes[0]) == len(successes) - 1, successes
        recent += [float(s) for s in successes[1:]]
        out.append((recent, rule.learned(recent)))
    return out


def test_best_is_success_first_then_score():
    assert better((0.1, 0.2), (0.0, 0.82))  # any success beats the best score earned standing
    assert better((0.5, 0.6), (0.5, 0.55)) and not better((0.5, 0.55), (0.5, 0.55))
    assert not better((0.4, 0.9), (0.5, 0.1))
    assert better((0.0, 0.0), (-math.inf, -math.inf))  # the first evaluation is the best so far
    assert evaluate.better is better  # docs/DECISIONS.md names it there


def test_streak_asks_each_of_the_last_evaluations_to_reach_the_bar():
    rule = StopRule(0.9, 2, "streak")
    got = run(rule, [[1.0], [0.8], [1.0], [0.9], [1.0]])
    assert got == [([1.0], False), ([1.0, 0.8], False), ([0.8, 1.0], False),
                   ([1.0, 0.9], True), ([0.9, 1.0], True)]


def test_pooled_asks_the_mean_of_the_last_evaluations():
    rule = StopRule(0.9, 2, "pooled")
    # means: -, 0.7, 0.7, 0.85, 0.9 (1.0 and 0.8: 9 of 10 episodes), where streak trains on
    got = run(rule, [[0.6], [0.8], [0.6], [1.0], [0.8]])
    assert [learned for _, learned in got] == [False] * 4 + [True]
    assert got[-1][0] == [1.0, 0.8] and not StopRule(0.9, 2, "streak").learned([1.0, 0.8])
    # a mean a rounding below the bar is at it: that of 0.8, 1.0, 1.0, 0.8 is 0.8999999999999999
    assert StopRule(0.9, 4, "pooled").learned([0.8, 1.0, 1.0, 0.8])
    assert not StopRule(0.9, 4, "pooled").learned([0.8, 1.0, 0.99, 0.8])


def test_confirm_repeats_an_evaluation_at_the_bar_and_pools_its_episodes():
    rule = StopRule(0.9, 3, "confirm")
    # 0.8: below the bar, no repeat; 1.0 repeated at 0.8 and 0.8: 0.867; 1.0 repeated at 1.0
    # and 0.8: 0.933, learned
    got = run(rule, [[0.8], [1.0, 0.8, 0.8], [1.0, 1.0, 0.8]])
    assert got == [([0.8], False), ([1.0, 0.8, 0.8], False), ([1.0, 1.0, 0.8], True)]
    # each evaluation starts afresh: a policy below the bar after repeats leaves nothing to pool
    assert run(rule, [[1.0, 0.6, 0.6], [0.8]])[-1] == ([0.8], False)
    assert rule.repeats(0.9 - 1e-12) == 2 and rule.repeats(0.89) == 0


def test_no_bar_never_stops_and_a_window_shorter_than_the_patience_waits():
    for name in ("streak", "pooled", "confirm"):
        assert not StopRule(0.0, 1, name).learned([1.0])
        assert StopRule(0.0, 3, name).repeats(1.0) == 0
        assert not StopRule(0.9, 2, name).learned([1.0])
    assert StopRule(0.9, 1, "streak").learned([0.95])
    assert StopRule(0.9, 3, "streak").after([0.1, 0.2, 0.3], 0.4) == [0.2, 0.3, 0.4]


@pytest.mark.parametrize("name", ["streak", "pooled", "confirm"])
def test_the_rule_of_a_config(name):
    config = TrainConfig(stop_success=0.8, stop_patience=4, stop_rule=name)
    assert StopRule.of(config) == StopRule(0.8, 4, name)
