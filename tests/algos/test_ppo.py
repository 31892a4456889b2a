"""PPO on a tiny real env: gathering, the update, truncation bootstraps, persistence."""

from __future__ import annotations

import copy
import dataclasses
import io
import math

import numpy as np
import pytest
import torch

from plaid.algos import losses
from plaid.algos.ppo import PPO, PPOConfig
from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.networks import NetConfig, build_policy, build_value

NUM_ENVS = 4
NET = NetConfig(hidden=(32, 32))
CONFIG = PPOConfig(num_steps=16, epochs=2, minibatch_size=32)
STAT_KEYS = {"policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction",
             "explained_variance", "lr", "std", "stopped_early", "updates"}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make(config: PPOConfig = CONFIG, seed: int = 0):
    """A PPO learner and a 4-env biped whose 0.3 s episodes are truncated at step 9."""
    env = BipedVectorEnv(NUM_ENVS, EnvConfig(episode_seconds=0.3), num_threads=1, seed=seed)
    torch.manual_seed(seed)
    algo = PPO(build_policy(NET), build_value(NET), config, NUM_ENVS)
    obs, _ = env.reset(seed=seed)
    return env, algo, obs


def rollout(env, algo, obs, steps: int | None = None):
    """Gather ``steps`` (default num_steps) env steps; the per-step records and the last obs."""
    records = []
    for _ in range(steps or algo.config.num_steps):
        actions = algo.act(obs)
        obs, reward, terminated, truncated, info = env.step(actions)
        algo.process_env_step(obs, reward, terminated, truncated, info)
        records.append((reward, terminated, truncated, info, obs))
    return records, obs


@pytest.fixture(scope="module")
def trained():
    """One learner after one rollout: its records (before the update) and the update's stats."""
    env, algo, obs = make()
    records, obs = rollout(env, algo, obs)
    final = [(s, ids.copy(), o.copy()) for s, ids, o in algo._final]
    stats = algo.update()
    return {"env": env, "algo": algo, "obs": obs, "records": records, "final": final,
            "stats": stats}


def test_ready_after_exactly_num_steps():
    env, algo, obs = make(PPOConfig(num_steps=5, epochs=1, minibatch_size=20))
    for round_ in range(2):
        for i in range(5):
            assert not algo.ready()
            actions = algo.act(obs)
            assert actions.shape == (NUM_ENVS, 11) and actions.dtype == np.float32
            obs, r, te, tr, info = env.step(actions)
            algo.process_env_step(obs, r, te, tr, info)
        assert algo.ready()
        algo.update()
        assert not algo.ready()  # the buffer starts over


def test_update_returns_finite_documented_stats(trained):
    stats = trained["stats"]
    assert set(stats) == STAT_KEYS
    for k, v in stats.items():
        assert isinstance(v, float), k
        if k != "explained_variance":  # nan only for a constant target
            assert math.isfinite(v), (k, v)
    assert stats["updates"] == 1.0
    assert stats["lr"] == CONFIG.lr
    assert stats["stopped_early"] in (0.0, 1.0)
    assert stats["value_loss"] >= 0 and stats["approx_kl"] >= 0
    assert 0.0 <= stats["clip_fraction"] <= 1.0
    # the initial std is exp(init_log_std) = exp(-1) and one update moves it little
    assert stats["std"] == pytest.approx(math.exp(NET.init_log_std), rel=0.05)
    # entropy of a diagonal Gaussian with 11 dims at about that std
    expected = 11 * (0.5 + 0.5 * math.log(2 * math.pi) + NET.init_log_std)
    assert stats["entropy"] == pytest.approx(expected, rel=0.05)
    assert trained["algo"].updates == 1


@pytest.mark.parametrize("dtype", ["float32", "bfloat16"])
def test_first_minibatch_ratio_is_exactly_one(monkeypatch, dtype):
    env, algo, obs = make(PPOConfig(num_steps=16, epochs=2, minibatch_size=32,
                                    update_dtype=dtype))
    rollout(env, algo, obs)
    calls = []
    real = losses.ppo_policy_loss

    def spy(log_prob, old_log_prob, advantages, clip):
        calls.append((log_prob.detach().clone(), old_log_prob.detach().clone()))
        return real(log_prob, old_log_prob, advantages, clip)

    monkeypatch.setattr(losses, "ppo_policy_loss", spy)
    stats = algo.update()
    # 64 samples, minibatches of 32, 2 epochs (unless stopped early by the KL safeguard)
    assert len(calls) == 4 or stats["stopped_early"] == 1.0
    log_prob, old = calls[0]
    ratio = torch.exp(log_prob - old)
    torch.testing.assert_close(ratio, torch.ones_like(ratio), atol=1e-6, rtol=0)
    first_kl = float(((ratio - 1) - torch.log(ratio)).mean())
    assert abs(first_kl) < 1e-6
    # later minibatches have moved: the policy did learn something
    assert any(not torch.allclose(lp, o, atol=1e-7) for lp, o in calls[1:])


def test_single_minibatch_single_epoch_reports_zero_kl():
    env, algo, obs = make(PPOConfig(num_steps=16, epochs=1, minibatch_size=64))
    rollout(env, algo, obs)
    stats = algo.update()
    assert stats["approx_kl"] == pytest.approx(0.0, abs=1e-6)
    assert stats["clip_fraction"] == 0.0


def test_bfloat16_update_moves_the_weights_as_the_float32_update_does():
    """The same rollout, updated once each way from the same weights: bfloat16 products change
    the step a little (not bit for bit) and not its direction."""
    steps = {}
    for dtype in ("float32", "bfloat16"):
        env, algo, obs = make(PPOConfig(num_steps=16, epochs=2, minibatch_size=32,
                                        update_dtype=dtype, max_kl=0.0))
        rollout(env, algo, obs)
        before = torch.cat([p.detach().flatten().clone() for p in algo.policy.parameters()])
        torch.manual_seed(1)  # the same minibatches
        algo.update()
        after = torch.cat([p.detach().flatten() for p in algo.policy.parameters()])
        steps[dtype] = after - before
    full, half = steps["float32"], steps["bfloat16"]
    assert not torch.equal(full, half)
    cosine = float(full @ half / (full.norm() * half.norm()))
    assert cosine > 0.95, cosine
    assert float(half.norm() / full.norm()) == pytest.approx(1.0, abs=0.1)


def test_truncated_steps_record_their_final_observations(trained):
    records, final = trained["records"], trained["final"]
    expected = []
    for step, (_, terminated, truncated, info, obs) in enumerate(records):
        cut = truncated & ~terminated
        if cut.any():
            ids = np.flatnonzero(cut)
            expected.append((step, ids, info["final_obs"][ids]))
            assert info["_final_obs"][ids].all()
            # the returned obs is the next episode's first: different from the last one
            assert not np.allclose(obs[ids], info["final_obs"][ids])
    assert expected, "0.3 s episodes must be truncated within 16 steps"
    assert len(final) == len(expected)
    for (s, ids, o), (es, eids, eo) in zip(final, expected):
        assert s == es
        np.testing.assert_array_equal(ids, eids)
        np.testing.assert_array_equal(o, eo)
        assert o.dtype == np.float32
    # terminated steps are not recorded
    for s, ids, _ in final:
        assert not records[s][1][ids].any()
    assert trained["algo"]._final == []  # cleared by the update


def test_update_bootstraps_truncations_from_the_final_observation(monkeypatch):
    env, algo, obs = make()
    records, _ = rollout(env, algo, obs)
    seen = {}
    real = losses.gae

    def spy(rewards, values, next_values, terminated, ended, gamma, lam):
        with torch.no_grad():  # the value net as the update sees it (normalisers updated)
            seen["final"] = [(s, ids, algo.value(torch.from_numpy(o)))
                             for s, ids, o in algo._final]
            seen["next_obs"] = algo.value(torch.from_numpy(algo._obs[1:]).reshape(
                -1, algo._obs.shape[-1])).reshape(values.shape)
        seen.update(values=values, next_values=next_values, terminated=terminated, ended=ended)
        return real(rewards, values, next_values, terminated, ended, gamma, lam)

    monkeypatch.setattr(losses, "gae", spy)
    algo.update()
    nv = seen["next_values"]
    assert seen["final"]
    cut = np.zeros(nv.shape, dtype=bool)
    for s, ids, v in seen["final"]:
        torch.testing.assert_close(nv[s, torch.from_numpy(ids)], v)
        cut[s, ids] = True
    # everywhere else: the value of the next observation in the buffer
    torch.testing.assert_close(nv[torch.from_numpy(~cut)], seen["next_obs"][torch.from_numpy(~cut)])
    ended = np.stack([te | tr for _, te, tr, _, _ in records])
    terminated = np.stack([te for _, te, _, _, _ in records])
    np.testing.assert_array_equal(seen["ended"].numpy(), ended)
    np.testing.assert_array_equal(seen["terminated"].numpy(), terminated)
    np.testing.assert_array_equal(cut, ended & ~terminated)


def test_normalizer_counts_grow_by_one_rollout_per_update():
    env, algo, obs = make()
    n = CONFIG.num_steps * NUM_ENVS
    for k in (1, 2):
        _, obs = rollout(env, algo, obs)
        algo.update()
        for module in (algo.policy, algo.value):
            counts = module.normalizer.count
            assert torch.all(counts == k * n), (k, counts.unique())


def _snapshot(algo: PPO) -> dict:
    return {"obs": algo._obs.copy(), "actions": algo._actions.copy(),
            "rewards": algo._rewards.copy(), "terminated": algo._terminated.copy(),
            "ended": algo._ended.copy(), "final": copy.deepcopy(algo._final), "t": algo._t}


def _restore(algo: PPO, snap: dict) -> None:
    algo._obs, algo._actions = snap["obs"].copy(), snap["actions"].copy()
    algo._rewards, algo._terminated = snap["rewards"].copy(), snap["terminated"].copy()
    algo._ended, algo._final = snap["ended"].copy(), copy.deepcopy(snap["final"])
    algo._t = snap["t"]


def _weights(algo: PPO) -> dict[str, torch.Tensor]:
    out = {f"policy.{k}": v.clone() for k, v in algo.policy.state_dict().items()}
    out.update({f"value.{k}": v.clone() for k, v in algo.value.state_dict().items()})
    return out


def test_state_dict_round_trips_and_reproduces_the_next_update():
    cfg = PPOConfig(num_steps=16, epochs=2, minibatch_size=32, lr_schedule="adaptive")
    env, algo, obs = make(cfg)
    _, obs = rollout(env, algo, obs)
    algo.update()  # so that Adam has moments and the adaptive rate has moved
    _, obs = rollout(env, algo, obs)  # a second rollout waiting in the buffer

    buf = io.BytesIO()
    torch.save(algo.state_dict(), buf)
    buf.seek(0)
    state = torch.load(buf, weights_only=True)
    snap = _snapshot(algo)

    torch.manual_seed(123)  # a learner with other initial weights
    other = PPO(build_policy(NET), build_value(NET), cfg, NUM_ENVS)
    other.load_state_dict(state)
    assert other.updates == algo.updates == 1 and other.lr == algo.lr
    for (k, a), b in zip(_weights(algo).items(), _weights(other).values()):
        assert torch.equal(a, b), k
    _restore(other, snap)
    assert other.ready()

    torch.manual_seed(7)
    stats_a = algo.update()
    torch.manual_seed(7)
    stats_b = other.update()
    assert stats_a.keys() == stats_b.keys()
    for k in stats_a:
        assert stats_a[k] == stats_b[k] or (math.isnan(stats_a[k]) and math.isnan(stats_b[k])), k
    for (k, a), b in zip(_weights(algo).items(), _weights(other).values()):
        assert torch.equal(a, b), k
    assert algo.lr == other.lr


def test_state_dict_holds_only_plain_data():
    env, algo, obs = make()
    state = algo.state_dict()
    assert set(state) >= {"policy", "value", "optimizer", "lr", "updates"}
    buf = io.BytesIO()
    torch.save(state, buf)
    buf.seek(0)
    torch.load(buf, weights_only=True)  # raises on anything but plain data


def test_load_state_dict_clears_a_partial_rollout():
    env, algo, obs = make()
    state = copy.deepcopy(algo.state_dict())
    rollout(env, algo, obs, steps=3)
    algo.load_state_dict(state)
    assert algo._t == 0 and algo._final == [] and not algo.ready()


@pytest.mark.parametrize("field, value", [
    ("num_steps", 0), ("epochs", 0), ("minibatch_size", -1), ("num_steps", 2.5),
    ("gamma", 1.5), ("gamma", -0.1), ("lam", 2.0),
    ("clip", 0.0), ("lr", -1e-3), ("desired_kl", 0.0),
    ("lr_schedule", "cosine"), ("update_dtype", "float16"),
    ("policy_average", 1.0), ("policy_average", -0.1), ("policy_average", "0.9"),
])
def test_config_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"ppo\.{field}"):
        PPOConfig(**{field: value})


def test_default_config_is_valid():
    cfg = PPOConfig()
    assert cfg.gamma == 0.95 and cfg.clip == 0.2


@pytest.mark.parametrize("field, value", [
    ("max_grad_norm", 0.0), ("max_grad_norm", -1.0), ("max_kl", -0.01), ("value_clip", -0.1),
])
def test_config_rejects_nonsensical_safeguards(field, value):
    with pytest.raises(ValueError, match=rf"ppo\.{field}"):
        PPOConfig(**{field: value})


def _params(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def test_the_averaged_policy_moves_part_of_the_way_to_the_trained_one():
    cfg = dataclasses.replace(CONFIG, policy_average=0.75)
    env, algo, obs = make(cfg)
    assert algo.actor is not algo.policy
    start = _params(algo.policy)
    for a, b in zip(start, _params(algo.actor)):
        assert torch.equal(a, b)  # the copy starts as the policy
    rollout(env, algo, obs)
    algo.update()
    trained = _params(algo.actor)
    assert any(not torch.equal(a, b) for a, b in zip(start, trained))
    for s, t, avg in zip(start, trained, _params(algo.policy)):
        torch.testing.assert_close(avg, 0.75 * s + 0.25 * t, rtol=0, atol=1e-6)
    # both see the same observations: one normaliser, one set of statistics
    for (name, a), b in zip(algo.policy.named_buffers(), algo.actor.buffers()):
        assert torch.equal(a, b), name


def test_averaging_leaves_the_training_as_it_was():
    """The actor of an averaging learner learns exactly what the plain learner's policy
    learns, from the same seed: acting, the rollout and the update are the actor's."""
    runs = []
    for average in (0.0, 0.9):
        env, algo, obs = make(dataclasses.replace(CONFIG, policy_average=average))
        for _ in range(2):
            _, obs = rollout(env, algo, obs)
            stats = algo.update()
        runs.append((_params(algo.actor), stats))
    (plain, plain_stats), (actor, actor_stats) = runs
    for a, b in zip(plain, actor):
        assert torch.equal(a, b)
    assert plain_stats == actor_stats


def test_an_averaging_state_round_trips_its_actor():
    cfg = dataclasses.replace(CONFIG, policy_average=0.5)
    env, algo, obs = make(cfg)
    rollout(env, algo, obs)
    algo.update()
    state = copy.deepcopy(algo.state_dict())
    torch.manual_seed(99)
    other = PPO(build_policy(NET), build_value(NET), cfg, NUM_ENVS)
    other.load_state_dict(state)
    for a, b in zip(_params(algo.actor) + _params(algo.policy),
                    _params(other.actor) + _params(other.policy)):
        assert torch.equal(a, b)
    plain = PPO(build_policy(NET), build_value(NET), CONFIG, NUM_ENVS).state_dict()
    with pytest.raises(KeyError, match="policy_average 0"):
        other.load_state_dict(plain)
