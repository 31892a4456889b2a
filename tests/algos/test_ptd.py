"""The positive-TD actor-critic (CACLA): actor mask, TD(0) critic, exploration, truncation,
exact state round trips, and a short real run."""

import copy
import io
import math

import numpy as np
import pytest
import torch

from plaid.algos import losses
from plaid.algos.ptd import PTD, PTDConfig
from plaid.config import ConfigError, apply_overrides, from_dict
from plaid.networks import NetConfig, build_policy, build_value
from plaid.task.observations import OBS_SIZE

TINY = NetConfig(hidden=(16,))
ACTION_DIM = 11


pytestmark = pytest.mark.usefixtures("one_torch_thread")


PLAIN = dict(actor_average=0.0, max_grad_norm=0.0)
"""The paper's update as it is: no averaged actor, no gradient clip (plaid's defaults add both)."""


def make(config: PTDConfig = PTDConfig(), num_envs: int = 4, seed: int = 0) -> PTD:
    torch.manual_seed(seed)
    return PTD(build_policy(TINY), build_value(TINY), config, num_envs)


def batch_of(obs, actions, rewards, next_obs, terminated, explored) -> dict[str, torch.Tensor]:
    return {"obs": torch.as_tensor(obs, dtype=torch.float32),
            "actions": torch.as_tensor(actions, dtype=torch.float32),
            "rewards": torch.as_tensor(rewards, dtype=torch.float32),
            "next_obs": torch.as_tensor(next_obs, dtype=torch.float32),
            "terminated": torch.as_tensor(terminated, dtype=torch.bool),
            "explored": torch.as_tensor(explored, dtype=torch.bool)}


def fake_step(algo: PTD, obs: np.ndarray, rng: np.random.Generator):
    """One step of a made-up env: random next observations, rewards, some episode ends."""
    actions = algo.act(obs)
    n = len(obs)
    next_obs = rng.standard_normal((n, OBS_SIZE)).astype(np.float32)
    rewards = rng.random(n).astype(np.float32)
    terminated = rng.random(n) < 0.05
    truncated = ~terminated & (rng.random(n) < 0.05)
    infos = {}
    if (terminated | truncated).any():
        infos = {"final_obs": rng.standard_normal((n, OBS_SIZE)).astype(np.float32),
                 "_final_obs": terminated | truncated}
    algo.process_env_step(next_obs, rewards, terminated, truncated, infos)
    return actions, next_obs


# --- the actor ---------------------------------------------------------------------------------


def test_actor_moves_only_towards_explored_positive_td_actions():
    lr = 0.05
    algo = make(PTDConfig(optimizer="sgd", momentum=0.0, actor_lr=lr, critic_lr=1e-3, **PLAIN))
    rng = np.random.default_rng(0)
    n = 12
    obs = rng.standard_normal((n, 54)).astype(np.float32)
    with torch.no_grad():
        v = algo.value(torch.from_numpy(obs)).numpy()
        mean0 = algo.policy(torch.from_numpy(obs)).numpy()
    # terminal steps: delta = r - V(s); +1 for the first 4 (explored) and the last 4 (not
    # explored), -1 for the middle 4 (explored)
    sign = np.array([1] * 4 + [-1] * 4 + [1] * 4, dtype=np.float32)
    explored = np.array([True] * 8 + [False] * 4)
    qualifies = explored & (sign > 0)
    actions = (mean0 + 0.3 * rng.standard_normal((n, ACTION_DIM))).astype(np.float32)
    batch = batch_of(obs, actions, v + sign, np.zeros_like(obs), np.ones(n), explored)

    # what one SGD step on the loss of the qualifying samples alone does, by hand:
    # d/dmu mean_q 0.5 ||mu - a||^2 = (mu - a) / n_q, pulled back through the net
    expected = copy.deepcopy(algo.policy)
    mu = expected(torch.from_numpy(obs[qualifies]))
    hand_loss = 0.5 * ((mu - torch.from_numpy(actions[qualifies])) ** 2).sum(-1).mean()
    hand_loss.backward()
    with torch.no_grad():
        for p in expected.parameters():
            if p.grad is not None:
                p -= lr * p.grad
    # the library's loss on the masked batch agrees with the hand-computed one
    td = torch.from_numpy(sign)
    lib_loss = losses.ptd_actor_loss(algo.policy(torch.from_numpy(obs)),
                                     torch.from_numpy(actions), td, torch.from_numpy(explored))
    assert float(lib_loss.detach()) == pytest.approx(float(hand_loss.detach()), rel=1e-6)

    stats = algo.gradient_step(batch)
    assert stats["actor_loss"] == pytest.approx(float(hand_loss.detach()), rel=1e-6)
    assert stats["explored"] == 8 and stats["positive_td"] == 4
    for (name, p), q in zip(algo.policy.named_parameters(), expected.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-7, msg=name)
    with torch.no_grad():
        mean1 = algo.policy(torch.from_numpy(obs)).numpy()
    before = np.linalg.norm(mean0 - actions, axis=1)
    after = np.linalg.norm(mean1 - actions, axis=1)
    assert (after[qualifies] < before[qualifies]).all()
    # log_std is not PTD's: no optimiser holds it
    assert all(p is not algo.policy.log_std for p in algo.actor_params)


def test_actor_ignores_negative_td_and_unexplored_samples():
    cfg = PTDConfig(optimizer="sgd", momentum=0.0, actor_lr=0.05, **PLAIN)
    rng = np.random.default_rng(1)
    n = 10
    obs = rng.standard_normal((n, 54)).astype(np.float32)
    explored = np.array([True] * 6 + [False] * 4)
    sign = np.array([1, 1, -1, -1, -1, -1, 1, 1, -1, 1], dtype=np.float32)
    a = make(cfg)
    with torch.no_grad():
        v = a.value(torch.from_numpy(obs)).numpy()
    actions = rng.standard_normal((n, ACTION_DIM)).astype(np.float32)
    other = actions.copy()
    ignored = ~(explored & (sign > 0))
    other[ignored] = rng.standard_normal((ignored.sum(), ACTION_DIM))
    b = make(cfg)
    a.gradient_step(batch_of(obs, actions, v + sign, obs, np.ones(n), explored))
    b.gradient_step(batch_of(obs, other, v + sign, obs, np.ones(n), explored))
    for p, q in zip(a.policy.parameters(), b.policy.parameters()):
        torch.testing.assert_close(p, q, rtol=0, atol=0)


def test_no_actor_step_without_a_qualifying_sample():
    algo = make(PTDConfig(optimizer="sgd", momentum=0.9, actor_lr=0.05, **PLAIN))
    obs = np.random.default_rng(2).standard_normal((6, 54)).astype(np.float32)
    before = [p.clone() for p in algo.policy.parameters()]
    with torch.no_grad():
        v = algo.value(torch.from_numpy(obs)).numpy()
    stats = algo.gradient_step(batch_of(obs, np.zeros((6, ACTION_DIM)), v - 1.0, obs,
                                        np.ones(6), np.ones(6)))
    assert stats["actor_steps"] == 0.0 and stats["actor_loss"] == 0.0
    for p, q in zip(algo.policy.parameters(), before):
        assert torch.equal(p, q)


def test_averaged_actor_is_a_polyak_average_of_the_trained_one():
    """With actor_average 0.75, the trained actor follows plain CACLA exactly, and the policy
    that acts is 0.75 of its previous weights plus 0.25 of the actor's, after every step."""
    sgd = dict(optimizer="sgd", momentum=0.0, actor_lr=0.05, max_grad_norm=0.0)
    plain = make(PTDConfig(**sgd, actor_average=0.0))
    averaged = make(PTDConfig(**sgd, actor_average=0.75))
    assert averaged.actor is not averaged.policy and plain.actor is plain.policy
    rng = np.random.default_rng(3)
    obs = rng.standard_normal((8, 54)).astype(np.float32)
    with torch.no_grad():
        v = plain.value(torch.from_numpy(obs)).numpy()
    batch = batch_of(obs, rng.standard_normal((8, ACTION_DIM)), v + 1.0, obs, np.ones(8),
                     np.ones(8))
    theta = [[p.detach().clone() for p in plain.actor_params]]
    for _ in range(2):
        plain.gradient_step(batch)
        averaged.gradient_step(batch)
        theta.append([p.detach().clone() for p in plain.actor_params])
    for i, (trained, acting) in enumerate(zip(averaged.actor_params, averaged._averaged)):
        torch.testing.assert_close(trained, theta[2][i])  # the actor is plain CACLA's
        by_hand = 0.75 * (0.75 * theta[0][i] + 0.25 * theta[1][i]) + 0.25 * theta[2][i]
        torch.testing.assert_close(acting, by_hand)
    # what acts and is evaluated is the average, not the trained actor
    x = torch.from_numpy(obs)
    with torch.no_grad():
        np.testing.assert_array_equal(averaged.policy.as_numpy()(obs), averaged.policy(x).numpy())
        assert not torch.allclose(averaged.policy(x), averaged.actor(x))
    # a state without the trained actor cannot resume an averaged learner
    with pytest.raises(KeyError, match="actor_average"):
        make(PTDConfig(**sgd, actor_average=0.75)).load_state_dict(plain.state_dict())


# --- the critic --------------------------------------------------------------------------------


def test_critic_step_is_semi_gradient_td0():
    lr = 0.01
    algo = make(PTDConfig(optimizer="sgd", momentum=0.0, critic_lr=lr, gamma=0.9, **PLAIN))
    rng = np.random.default_rng(3)
    obs = rng.standard_normal((5, 54)).astype(np.float32)
    nxt = rng.standard_normal((5, 54)).astype(np.float32)
    rewards = np.array([0.5, 1.0, 0.0, 0.2, 0.7], dtype=np.float32)
    term = np.array([False, True, False, False, True])
    expected = copy.deepcopy(algo.value)
    with torch.no_grad():
        v_next = expected(torch.from_numpy(nxt)).numpy()
    targets = rewards + 0.9 * np.where(term, 0.0, v_next)
    loss = 0.5 * ((expected(torch.from_numpy(obs)) - torch.from_numpy(targets)) ** 2).mean()
    loss.backward()
    with torch.no_grad():
        for p in expected.parameters():
            p -= lr * p.grad
    batch = batch_of(obs, np.zeros((5, ACTION_DIM)), rewards, nxt, term, np.zeros(5))
    torch.testing.assert_close(algo.td_targets(batch), torch.from_numpy(targets))
    stats = algo.gradient_step(batch)
    assert stats["critic_loss"] == pytest.approx(float(loss.detach()), rel=1e-6)
    for p, q in zip(algo.value.parameters(), expected.parameters()):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-7)


def test_critic_converges_to_td0_fixed_point():
    # a chain s0 -> s1 -> end: r(s0) = 0.5, r(s1) = 1 (terminal), and a state s2 whose episode
    # was truncated with last state s1 (bootstraps from V(s1)) and reward 0.2. gamma = 0.95:
    # V(s1) = 1, V(s0) = 0.5 + 0.95 * 1 = 1.45, V(s2) = 0.2 + 0.95 * 1 = 1.15
    algo = make(PTDConfig(optimizer="adam", critic_lr=3e-3, actor_lr=1e-4, gamma=0.95))
    s = np.eye(3, 54, dtype=np.float32) * 2.0
    batch = batch_of(s[[0, 1, 2]], np.zeros((3, ACTION_DIM)), [0.5, 1.0, 0.2], s[[1, 0, 1]],
                     [False, True, False], [False, False, False])
    for _ in range(600):
        algo.gradient_step(batch)
    with torch.no_grad():
        v = algo.value(torch.from_numpy(s)).numpy()
    np.testing.assert_allclose(v, [1.45, 1.0, 1.15], atol=1e-3)


# --- exploration -------------------------------------------------------------------------------


def test_epsilon_schedule():
    cfg = PTDConfig(epsilon_start=0.2, epsilon_end=0.1, epsilon_anneal_steps=100_000)
    assert cfg.epsilon(0) == pytest.approx(0.2)
    assert cfg.epsilon(25_000) == pytest.approx(0.175)
    assert cfg.epsilon(50_000) == pytest.approx(0.15)
    assert cfg.epsilon(100_000) == pytest.approx(0.1)
    assert cfg.epsilon(1_000_000) == pytest.approx(0.1)
    assert PTDConfig(epsilon_anneal_steps=0).epsilon(0) == pytest.approx(0.1)
    algo = make(cfg)
    assert algo.epsilon == pytest.approx(0.2)
    algo.grad_steps = 50_000  # the schedule runs on gradient steps
    assert algo.epsilon == pytest.approx(0.15)


@pytest.mark.parametrize("grad_steps, eps", [(0, 0.2), (100_000, 0.1)])
def test_exploration_statistics(grad_steps, eps):
    n = 20_000
    algo = make(num_envs=n)
    algo.grad_steps = grad_steps
    obs = np.random.default_rng(4).standard_normal((n, OBS_SIZE)).astype(np.float32)
    actions = algo.act(obs)
    with torch.no_grad():
        mean = algo.policy(torch.from_numpy(obs)).numpy()
    assert np.abs(mean).max() < 0.5  # nothing clipped at this test's scale but the noise's tails
    explored = (actions != mean).any(axis=1)
    sigma = math.sqrt(eps * (1 - eps) / n)
    assert abs(explored.mean() - eps) < 4 * sigma
    np.testing.assert_array_equal(actions[~explored], mean[~explored])  # the mean, exactly
    noise = (actions - mean)[explored]
    assert noise.std() == pytest.approx(0.2, rel=0.02)
    assert abs(noise.mean()) < 0.005
    assert np.abs(actions).max() <= 1.0
    algo.process_env_step(obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), {})
    np.testing.assert_array_equal(algo.buffer.explored[:n], explored)
    np.testing.assert_array_equal(algo.buffer.actions[:n], actions)


# --- episode ends ------------------------------------------------------------------------------


def test_truncated_steps_bootstrap_from_final_obs_terminated_do_not():
    algo = make(PTDConfig(gamma=0.9), num_envs=3)
    rng = np.random.default_rng(5)
    obs = rng.standard_normal((3, OBS_SIZE)).astype(np.float32)
    algo.act(obs)
    next_obs = rng.standard_normal((3, OBS_SIZE)).astype(np.float32)  # envs 1, 2: new episodes
    final = np.zeros((3, OBS_SIZE), dtype=np.float32)
    final[1] = np.nan  # a physics failure's garbage: must not leak into any target
    final[2] = rng.standard_normal(OBS_SIZE)
    terminated = np.array([False, True, False])
    truncated = np.array([False, False, True])
    rewards = np.array([0.3, 0.0, 0.6], dtype=np.float32)
    algo.process_env_step(next_obs, rewards, terminated, truncated,
                          {"final_obs": final, "_final_obs": terminated | truncated})
    buf = algo.buffer
    np.testing.assert_array_equal(buf.obs[:3], obs[:, :54])
    np.testing.assert_array_equal(buf.next_obs[0], next_obs[0, :54])
    np.testing.assert_array_equal(buf.next_obs[2], final[2, :54])
    np.testing.assert_array_equal(buf.terminated[:3], terminated)
    targets = algo.td_targets(buf.batch(np.arange(3))).numpy()
    with torch.no_grad():
        v = algo.value(torch.from_numpy(np.stack([next_obs[0], final[2]]))).numpy()
    np.testing.assert_allclose(targets, [0.3 + 0.9 * v[0], 0.0, 0.6 + 0.9 * v[1]], atol=1e-6)


# --- schedule and persistence ------------------------------------------------------------------


def test_ready_schedule_and_normalizers():
    cfg = PTDConfig(batch_size=8, warmup_steps=40, steps_per_update=3, grad_steps_per_update=2)
    algo = make(cfg, num_envs=4)
    rng = np.random.default_rng(6)
    obs = rng.standard_normal((4, OBS_SIZE)).astype(np.float32)
    readies = []
    for _ in range(15):
        _, obs = fake_step(algo, obs, rng)
        readies.append(algo.ready())
        if algo.ready():
            stats = algo.update()
    # warm-up until 40 transitions (10 steps), then every 3 steps
    assert readies == [False] * 9 + [True, False, False, True, False, False]
    assert stats["grad_steps"] == 4 and stats["updates"] == 2
    # both normalisers took in the same observations, all gathered up to the last update
    assert float(algo.policy.normalizer.count[0]) == 52
    torch.testing.assert_close(algo.policy.normalizer.mean, algo.value.normalizer.mean)


@pytest.mark.parametrize("actor_average", [0.0, 0.9])
def test_state_dict_round_trip_continues_exactly(tmp_path, actor_average):
    cfg = PTDConfig(batch_size=8, warmup_steps=32, steps_per_update=4, grad_steps_per_update=3,
                    replay_size=50, optimizer="sgd",  # a small ring that wraps
                    actor_average=actor_average)
    algo = make(cfg, num_envs=4)
    rng = np.random.default_rng(7)
    obs = rng.standard_normal((4, OBS_SIZE)).astype(np.float32)
    for _ in range(22):
        _, obs = fake_step(algo, obs, rng)
        if algo.ready():
            algo.update()
    assert algo.updates >= 2 and len(algo.buffer) == 50
    path = tmp_path / "ptd.pt"
    torch.save(algo.state_dict(), path)
    state = torch.load(path, weights_only=True)
    other = make(cfg, num_envs=4, seed=123)
    other.load_state_dict(state)

    env_a, env_b = np.random.default_rng(8), np.random.default_rng(8)
    obs_a, obs_b = obs.copy(), obs.copy()
    stats_a = stats_b = None
    for _ in range(6):
        act_a, obs_a = fake_step(algo, obs_a, env_a)
        act_b, obs_b = fake_step(other, obs_b, env_b)
        np.testing.assert_array_equal(act_a, act_b)
        assert algo.ready() == other.ready()
        if algo.ready():
            stats_a, stats_b = algo.update(), other.update()
    assert stats_a is not None
    assert stats_a == stats_b
    for p, q in zip(algo.policy.state_dict().values(), other.policy.state_dict().values()):
        assert torch.equal(p, q)
    for p, q in zip(algo.value.state_dict().values(), other.value.state_dict().values()):
        assert torch.equal(p, q)
    for p, q in zip(algo.actor.state_dict().values(), other.actor.state_dict().values()):
        assert torch.equal(p, q)
    buf = io.BytesIO()
    torch.save(other.state_dict(), buf)  # and the restored one saves again
    buf.seek(0)
    assert torch.load(buf, weights_only=True)["grad_steps"] == other.grad_steps


# --- config ------------------------------------------------------------------------------------


@pytest.mark.parametrize("field, value", [
    ("batch_size", 0), ("replay_size", -1), ("gamma", 1.5), ("actor_lr", 0.0),
    ("critic_lr", -1e-3), ("epsilon_start", 2.0), ("noise_std", 0.0), ("momentum", 1.0),
    ("optimizer", "rmsprop"), ("warmup_steps", -1), ("steps_per_update", 0),
    ("actor_average", 1.0), ("actor_average", -0.1),
])
def test_config_errors_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"ptd.{field}"):
        PTDConfig(**{field: value})


def test_config_from_train_config_overrides():
    from plaid.train.runner import TrainConfig

    cfg = apply_overrides(TrainConfig(algo="ptd"), ["ptd.actor_lr=0.001", "ptd.optimizer=adam"])
    assert cfg.ptd.actor_lr == 0.001 and cfg.ptd.optimizer == "adam"
    with pytest.raises(ConfigError, match="ptd"):
        from_dict(TrainConfig, {"ptd": {"batch_size": 0}})


# --- a real run --------------------------------------------------------------------------------


def test_short_real_run_and_cacla_alias(tmp_path):
    from plaid.train.checkpoint import load_checkpoint
    from plaid.train.runner import Trainer, TrainConfig, make_algorithm

    config = TrainConfig(task="flat", algo="ptd", num_envs=8, total_steps=3000, eval_every=0,
                         eval_episodes=2, eval_seconds=1.0, net=NetConfig(hidden=(32, 32)),
                         torch_threads=1, physics_threads=1)
    trainer = Trainer(config, tmp_path / "run")
    assert isinstance(trainer.algo, PTD)
    summary = trainer.run(progress=False)
    assert summary["steps"] >= 3000 and summary["updates"] >= 1
    assert math.isfinite(summary["score"])
    data = load_checkpoint(tmp_path / "run" / "checkpoints" / "latest.pt", require=("algo",))
    assert data["algo"]["grad_steps"] == trainer.algo.grad_steps
    fresh = PTD(build_policy(config.net), build_value(config.net), config.ptd, 8)
    fresh.load_state_dict(data["algo"])
    assert len(fresh.buffer) == len(trainer.algo.buffer)
    header = (tmp_path / "run" / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"actor_loss", "critic_loss", "td_error", "positive_td_fraction",
            "epsilon"} <= set(header)

    alias = TrainConfig(algo="cacla", net=NetConfig(hidden=(8,)))
    algo = make_algorithm(alias, build_policy(alias.net), build_value(alias.net))
    assert isinstance(algo, PTD) and algo.name == "ptd"
