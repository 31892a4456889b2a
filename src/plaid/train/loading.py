"""Networks and policies from a run directory or a checkpoint: the start of a transfer (an
``init``), a distillation's experts, and a trained policy to act with.

    policy, value, data = load_networks("runs/flat", "sighted")  # blind -> sighted by injection
    act, config = load_policy("runs/flat")  # numpy observations -> mean actions
"""

from __future__ import annotations

from pathlib import Path

from plaid.networks import from_spec, inject_terrain
from plaid.train.checkpoint import CheckpointError, load_checkpoint, resolve
from plaid.train.config import TrainConfig


def load_networks(source: str | Path, kind: str | None = None):
    """Policy and value function of a run or checkpoint, made sighted if ``kind`` asks."""
    data = load_checkpoint(resolve(source), require=("policy_spec", "value_spec", "algo"))
    policy = from_spec(data["policy_spec"])
    value = from_spec(data["value_spec"])
    policy.load_state_dict(data["algo"]["policy"])
    value.load_state_dict(data["algo"]["value"])
    have = data["policy_spec"]["kind"]
    if kind is not None and kind != have:
        if (have, kind) != ("blind", "sighted"):
            raise CheckpointError(f"cannot turn a {have} policy into a {kind} one; input "
                                  f"injection goes from blind to sighted")
        policy, value = inject_terrain(policy), inject_terrain(value)
    return policy, value, data


def load_policy_module(source: str | Path, which: str = "best"):
    """The policy module (in eval mode) of a run or checkpoint, and the config it was trained
    with."""
    from plaid.config import from_dict

    data = load_checkpoint(resolve(source, which), require=("policy_spec", "algo", "trainer"))
    policy = from_spec(data["policy_spec"])
    policy.load_state_dict(data["algo"]["policy"])
    return policy.eval(), from_dict(TrainConfig, data["trainer"]["config"])


def load_policy(source: str | Path, which: str = "best"):
    """The deterministic policy (numpy observations -> mean actions) of a run or checkpoint,
    and the config it was trained with."""
    policy, config = load_policy_module(source, which)
    return policy.frozen(), config
