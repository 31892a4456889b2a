"""The learner registry (``plaid.train.learners``)."""

from __future__ import annotations

import dataclasses

import pytest

from plaid.algos.distill import Distill
from plaid.algos.ppo import PPO
from plaid.algos.ptd import PTD
from plaid.networks import NetConfig, build_policy, build_value
from plaid.train import learners, runner
from plaid.train.config import ALGOS, TrainConfig

pytestmark = pytest.mark.usefixtures("one_torch_thread")

CONFIG = TrainConfig(num_envs=4, net=NetConfig(hidden=(16, 16)))


def test_every_algo_a_config_allows_has_a_learner_and_cacla_is_ptd():
    assert set(ALGOS) == set(learners.LEARNERS) | set(learners.ALIASES)
    assert learners.learner("cacla") is learners.learner("ptd")
    assert runner.make_algorithm is learners.make_algorithm  # tests and old code import it there
    with pytest.raises(ValueError, match="no learner 'sac'; the learners are cacla, distill"):
        learners.learner("sac")


@pytest.mark.parametrize("algo, cls", [("ppo", PPO), ("ptd", PTD), ("cacla", PTD)])
def test_make_algorithm_builds_the_learner_of_the_config(algo, cls):
    config = dataclasses.replace(CONFIG, algo=algo)
    algo = learners.make_algorithm(config, build_policy(config.net), build_value(config.net))
    assert type(algo) is cls


def test_a_distillation_loads_each_expert_once(tmp_path, monkeypatch):
    calls = []
    expert = (build_policy(CONFIG.net), build_value(CONFIG.net))

    def load(path, kind=None, env=None):
        calls.append((path, env))
        return (*expert, {})

    monkeypatch.setattr(learners, "load_networks", load)
    (tmp_path / "a.pt").touch()
    (tmp_path / "b.pt").touch()
    config = dataclasses.replace(CONFIG, algo="distill", tasks=("flat", "incline", "steps"),
                                 experts={"flat": str(tmp_path / "a.pt"),
                                          "incline": str(tmp_path / "a.pt"),
                                          "steps": str(tmp_path / "b.pt")})
    algo = learners.make_algorithm(config, build_policy(config.net), build_value(config.net))
    assert type(algo) is Distill
    assert calls == [(tmp_path / "a.pt", config.env), (tmp_path / "b.pt", config.env)]
