"""The learners' shared plumbing: the state dict every learner writes (keys unchanged, so old
checkpoints load), counters, the normaliser feed and the finiteness guard."""

import math

import numpy as np
import pytest
import torch

from plaid.algos.base import Algorithm, check_finite
from plaid.algos.distill import Distill, DistillConfig
from plaid.algos.ppo import PPO, PPOConfig
from plaid.algos.ptd import PTD, PTDConfig
from plaid.networks import NetConfig, build_policy, build_value
from plaid.task.observations import OBS_SIZE

TINY = NetConfig(hidden=(8,))

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _nets():
    return build_policy(TINY), build_value(TINY)


def _learners() -> dict[str, Algorithm]:
    torch.manual_seed(0)
    return {
        "ppo": PPO(*_nets(), PPOConfig(num_steps=4), 2),
        "ptd": PTD(*_nets(), PTDConfig(replay_size=64, batch_size=8, actor_average=0.0), 2),
        "distill": Distill(*_nets(), {"flat": _nets()}, ["flat", "flat"],
                           DistillConfig(num_steps=4, dataset_size=0), 2, seed=0),
    }


# the keys each learner wrote before its plumbing moved into algos/base.py, less those it never
# read back (NOT_READ)
KEYS = {
    "ppo": {"policy", "value", "optimizer", "lr", "updates"},
    "ptd": {"policy", "value", "actor_optimizer", "critic_optimizer", "updates", "grad_steps",
            "env_steps", "steps_since_update", "new_since_update", "rng", "replay"},
    "distill": {"policy", "value", "optimizer", "tasks", "env_tasks", "updates", "grad_steps",
                "env_steps", "steps_since_update", "new_since_update", "expert_actions", "rng",
                "dataset"},
}
NOT_READ = {"ppo": {}, "ptd": {"epsilon": 0.25}, "distill": {"beta": 0.5, "noise": 0.1}}
"""What a learner's state held until issue 41 and no load read: PTD's exploration rate and
distillation's anneal, functions of the saved counters."""


@pytest.mark.parametrize("name", sorted(KEYS))
def test_every_learner_writes_the_state_keys_it_always_wrote(name):
    algo = _learners()[name]
    state = algo.state_dict()
    assert set(state) == KEYS[name]
    for counter in algo.counters:
        assert state[counter] == 0 and isinstance(state[counter], int)


@pytest.mark.parametrize("name", sorted(KEYS))
def test_an_old_state_with_the_fields_never_read_still_loads(name):
    algo, other = _learners()[name], _learners()[name]
    with torch.no_grad():
        for p in algo.policy.parameters():
            p.add_(1.0)
    algo.updates = 3
    old = {**algo.state_dict(), **NOT_READ[name]}
    other.load_state_dict(old)
    assert other.updates == 3
    for p, q in zip(algo.policy.state_dict().values(), other.policy.state_dict().values()):
        assert torch.equal(p, q)
    assert set(other.state_dict()) == KEYS[name]


@pytest.mark.parametrize("name", sorted(KEYS))
def test_load_state_dict_restores_weights_optimisers_and_counters(name):
    algo, other = _learners()[name], _learners()[name]
    with torch.no_grad():
        for p in algo.policy.parameters():
            p.add_(1.0)
    for i, counter in enumerate(algo.counters):
        setattr(algo, counter, 10 + i)
    other.load_state_dict(algo.state_dict())
    for counter in algo.counters:
        assert getattr(other, counter) == getattr(algo, counter)
    for p, q in zip(algo.policy.state_dict().values(), other.policy.state_dict().values()):
        assert torch.equal(p, q)
    assert other.optimizers().keys() == algo.optimizers().keys()


def test_buffered_learners_feed_the_normalisers_only_the_rows_since_the_update():
    torch.manual_seed(0)
    algo = PTD(*_nets(), PTDConfig(replay_size=64, batch_size=8), 2)
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(3):
        obs = rng.standard_normal((2, OBS_SIZE)).astype(np.float32)
        algo.act(obs)
        algo.process_env_step(obs, np.zeros(2), np.zeros(2, bool), np.zeros(2, bool), {})
        rows.append(obs)
    assert (algo.env_steps, algo.new_since_update, algo.steps_since_update) == (6, 6, 3)
    algo.update_normalizers()
    seen = np.concatenate(rows)[:, :algo.policy.obs_dim]
    for module in (algo.policy, algo.value):
        assert torch.all(module.normalizer.count == 6)
        np.testing.assert_allclose(module.normalizer.mean.numpy(),
                                   seen.astype(np.float64).mean(0), rtol=1e-12, atol=1e-12)
    algo.count_update()
    assert (algo.updates, algo.new_since_update, algo.steps_since_update) == (1, 0, 0)
    assert algo.env_steps == 6
    algo.update_normalizers()  # nothing new: nothing taken in
    assert torch.all(algo.policy.normalizer.count == 6)


def test_check_finite_names_the_learner_and_looks_only_at_its_keys():
    check_finite({"loss": 1.0, "ev": math.nan}, ["loss"], "PPO")  # ev is not checked
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(FloatingPointError, match="PTD update produced non-finite values"):
            check_finite({"loss": bad, "ev": 0.0}, ["loss", "ev"], "PTD")
    check_finite({"loss": math.nan}, [], "distillation")


def test_auto_update_dtype_is_bfloat16_only_where_the_cpu_multiplies_in_it(monkeypatch):
    """"auto" means bfloat16 on a CPU with native bfloat16 products and float32 elsewhere,
    where torch emulates them (5.5x slower training on this project's AVX2 machine); the
    explicit dtypes mean themselves on any CPU."""
    from plaid.algos import base

    for native, want in ((True, "bfloat16"), (False, "float32")):
        monkeypatch.setattr(base, "native_bfloat16", lambda native=native: native)
        assert base.resolve_update_dtype("auto") == want
        assert base.update_precision("auto").fast_dtype == torch.bfloat16
        assert base.update_precision("auto")._enabled is (want == "bfloat16")
        assert base.resolve_update_dtype("float32") == "float32"
        assert base.resolve_update_dtype("bfloat16") == "bfloat16"
    # the probe is this CPU's: the instructions torch reports
    monkeypatch.undo()
    cpu = torch.cpu
    assert base.native_bfloat16() is bool(cpu._is_avx512_bf16_supported()
                                          or cpu._is_amx_tile_supported())
