"""The effective config: what a training config computes, and nothing else."""

import dataclasses

import pytest

from plaid.algos import base
from plaid.algos.config import DistillConfig, PPOConfig
from plaid.task.shaping import TrainingShaping
from plaid.train.config import TrainConfig
from plaid.train.effective import effective_config, resolved


def test_only_the_algorithms_own_learner_section_is_kept():
    ppo = effective_config(TrainConfig(algo="ppo"))
    assert "ppo" in ppo and "ptd" not in ppo and "distill" not in ppo
    ptd = effective_config(TrainConfig(algo="ptd"))
    assert "ptd" in ptd and "ppo" not in ptd and "distill" not in ptd
    # a PPO run does not compute another distillation schedule
    other = TrainConfig(algo="ppo", distill=DistillConfig(anneal_updates=7))
    assert effective_config(other) == ppo


def test_cacla_is_ptd():
    assert effective_config(TrainConfig(algo="cacla")) == effective_config(TrainConfig(algo="ptd"))
    assert effective_config(TrainConfig(algo="cacla"))["algo"] == "ptd"


def test_runtime_fields_and_neutral_fields_are_left_out():
    data = effective_config(TrainConfig())
    for name in ("torch_threads", "physics_threads", "checkpoint_seconds", "stop_rule"):
        assert name not in data
    assert "policy_average" not in data["ppo"]
    assert "foothold" not in data["env"]["training"]
    assert "ground" not in data["env"] and "ground_boxes" not in data["env"]
    assert "clip_init_epochs" not in data  # no clip fit: its epochs mean nothing
    assert "routed_tasks" not in data
    assert data["seed"] == 0 and data["ppo"]["epochs"] == 3  # what it computes stays


def test_a_field_off_its_neutral_value_is_kept():
    boxes = TrainConfig(env=dataclasses.replace(TrainConfig().env, ground="boxes"))
    data = effective_config(boxes)
    assert data["env"]["ground"] == "boxes" and data["env"]["ground_boxes"] == 72
    data = effective_config(TrainConfig(stop_rule="pooled", ppo=PPOConfig(policy_average=0.9),
                                        clip_init_steps=512))
    assert data["stop_rule"] == "pooled" and data["ppo"]["policy_average"] == 0.9
    assert data["clip_init_steps"] == 512 and data["clip_init_epochs"] == 10
    env = dataclasses.replace(TrainConfig().env, training=TrainingShaping(
        terrains={"mixed": {"terrains": ["flat", "steps"]}}))
    routed = TrainConfig(algo="distill", tasks=("flat", "steps"), routed_tasks=("mixed",),
                         experts={"flat": "a", "steps": "b"}, env=env)
    assert effective_config(routed)["routed_tasks"] == ["mixed"]


@pytest.mark.parametrize("native, want", [(True, "bfloat16"), (False, "float32")])
def test_auto_is_the_dtype_this_cpu_uses(native, want, monkeypatch):
    monkeypatch.setattr(base, "native_bfloat16", lambda: native)
    config = TrainConfig(ppo=PPOConfig(update_dtype="auto"),
                         distill=DistillConfig(update_dtype="auto"))
    assert resolved(config).ppo.update_dtype == want
    assert resolved(config).distill.update_dtype == want
    assert effective_config(config)["ppo"]["update_dtype"] == want
    explicit = TrainConfig(ppo=PPOConfig(update_dtype=want))
    assert effective_config(config) == effective_config(explicit)


def test_without_auto_the_config_is_its_own_resolution():
    config = TrainConfig(ppo=PPOConfig(update_dtype="bfloat16"))
    assert resolved(config) is config
