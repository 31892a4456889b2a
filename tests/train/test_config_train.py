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
