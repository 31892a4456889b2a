"""plaid.train.config: the training config and every config it holds import without torch, and
plaid.train.runner re-exports them."""

import subprocess
import sys

CHECK = """
import sys
import plaid.train.config
from plaid.config import from_dict, to_dict
from plaid.train.config import ALGOS, RUNTIME_FIELDS, TrainConfig
config = from_dict(TrainConfig, {"algo": "ptd", "net": {"kind": "sighted"}, "ptd": {"gamma": 0.9}})
assert from_dict(TrainConfig, to_dict(config)) == config
assert config.ptd.epsilon(0) == 0.2
assert "torch" not in sys.modules, "torch was imported"
"""


def test_the_training_config_imports_without_torch():
    done = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    # the check itself can fail: with torch imported first it does
    done = subprocess.run([sys.executable, "-c", "import torch\n" + CHECK], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode != 0 and "torch was imported" in done.stderr


def test_the_runner_reexports_the_config():
    from plaid.train import config, runner

    assert runner.TrainConfig is config.TrainConfig
    assert runner.RUNTIME_FIELDS is config.RUNTIME_FIELDS and runner.ALGOS is config.ALGOS
    assert config.TrainConfig().ppo == runner.TrainConfig().ppo


FIVE = ("flat", "incline", "steps", "slopes", "gaps")


def test_equal_task_weights_give_the_tasks_in_turn():
    from plaid.train.config import TrainConfig

    plain = TrainConfig(tasks=FIVE, num_envs=12)
    assert plain.env_tasks() == [FIVE[i % 5] for i in range(12)]
    assert TrainConfig(tasks=FIVE, num_envs=12, task_weights={"gaps": 1.0}).env_tasks() \
        == plain.env_tasks()


def test_task_weights_share_the_envs_in_proportion():
    from plaid.train.config import TrainConfig

    # weights 2, 1: credit (2, 1) -> flat; (1, 2) -> incline; (3, 0) -> flat; (2, 1) -> flat ...
    two_one = TrainConfig(tasks=("flat", "incline"), num_envs=6, task_weights={"flat": 2})
    assert two_one.env_tasks() == ["flat", "incline", "flat"] * 2
    # gaps at 2 of 6 weight units on 12 envs: 4 envs, the rest 2 each
    envs = TrainConfig(tasks=FIVE, num_envs=12, task_weights={"gaps": 2}).env_tasks()
    assert {t: envs.count(t) for t in FIVE} == {"flat": 2, "incline": 2, "steps": 2,
                                                 "slopes": 2, "gaps": 4}
    # a weight for a task the run does not have is ignored (one setting for every stage)
    assert TrainConfig(task="flat", num_envs=3, task_weights={"gaps": 5}).env_tasks() \
        == ["flat"] * 3


def test_bad_task_weights_name_the_field():
    import pytest

    from plaid.train.config import TrainConfig

    for weights, match in (({"gaps": 0}, "task_weights.gaps must be a number > 0"),
                           ({"gaps": "2"}, "task_weights.gaps must be a number > 0"),
                           ({"lava": 1}, "task_weights: unknown terrain 'lava'")):
        with pytest.raises(ValueError, match=match):
            TrainConfig(tasks=("flat", "gaps"), task_weights=weights)
    with pytest.raises(ValueError, match="leave flat without an env on 4 envs"):
        TrainConfig(tasks=("flat", "gaps"), num_envs=4, task_weights={"gaps": 100})
    with pytest.raises(ValueError, match=r"num_envs \(2\) must be at least the number of tasks"):
        TrainConfig(tasks=FIVE, num_envs=2)


def test_the_envs_terrain_is_the_task_and_a_set_of_it_is_an_error(tmp_path, capsys):
    from plaid.cli import main
    from plaid.config import apply_overrides, to_dict
    from plaid.train.config import TrainConfig

    # a config.yaml holds the task's terrain; another --task takes the run to that task
    saved = apply_overrides(TrainConfig(), [], {"task": "steps"})
    assert to_dict(saved)["env"]["terrain"] == "steps"
    again = apply_overrides(saved, [], {"task": "gaps"})
    assert again.env.terrain == again.env_config.terrain == "gaps"
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), "--set", "env.terrain=slopes"]) == 2
    assert "--set env.terrain: a run's terrain is its task; use --task" in capsys.readouterr().err
    assert not out.exists()
