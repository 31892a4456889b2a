"""DAgger distillation: the anneal, who acts, frozen experts, labels from the right expert, a
student distilled from two experts on a real two-terrain env, the KL variant, exact state round
trips and config validation."""

import copy
import io

import numpy as np
import pytest
import torch

from plaid.algos.distill import Distill, DistillConfig, gaussian_kl
from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.networks import NetConfig, build_policy, build_value
from plaid.task.observations import OBS_SIZE

TINY = NetConfig(kind="sighted", hidden=(16,), conv_filters=2, terrain_dense=4)
SIGHTED = NetConfig(kind="sighted", hidden=(32, 32))
ACTION_DIM = 11


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make_expert(seed: int, cfg: NetConfig = TINY, log_std: float = -1.0,
                norm_obs: np.ndarray | None = None):
    """A policy and critic with their own random weights, means of order 1 (not the 0.01 of a
    fresh policy) and a normaliser fed ``norm_obs`` (default: made-up observations), so that
    experts clearly differ."""
    torch.manual_seed(seed)
    policy, value = build_policy(cfg), build_value(cfg)
    with torch.no_grad():
        torch.nn.init.orthogonal_(policy.net.out.weight, gain=0.3)
        policy.log_std.fill_(log_std)
    if norm_obs is None:
        norm_obs = torch.randn(64, OBS_SIZE) * 2.0 + 0.1 * seed
    policy.update_normalizer(norm_obs)
    value.update_normalizer(norm_obs)
    return policy, value


def make(config: DistillConfig, env_tasks=("flat", "steps", "flat", "steps"), seed: int = 0,
         experts=None, student_cfg: NetConfig = TINY) -> Distill:
    if experts is None:
        experts = {"flat": make_expert(1), "steps": make_expert(2)}
    torch.manual_seed(100 + seed)
    return Distill(build_policy(student_cfg), build_value(student_cfg), experts, list(env_tasks),
                   config, len(env_tasks), seed=seed)


def fake_rollout(algo: Distill, rng: np.random.Generator, steps: int | None = None):
    """Gather ``steps`` (default: one update's worth) steps of made-up observations."""
    for _ in range(algo.config.num_steps if steps is None else steps):
        obs = rng.standard_normal((algo.num_envs, OBS_SIZE)).astype(np.float32)
        algo.act(obs)
        n = algo.num_envs
        algo.process_env_step(obs, np.zeros(n, np.float32), np.zeros(n, bool),
                              np.zeros(n, bool), {})


def snapshot(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


# --- the schedule and who acts -----------------------------------------------------------------

def test_anneal_schedule_hand_values():
    cfg = DistillConfig(anneal_updates=10, beta_start=1.0, beta_end=0.0,
                        noise_start=0.4, noise_end=0.1)
    assert [cfg.beta(u) for u in (0, 5, 10, 25)] == pytest.approx([1.0, 0.5, 0.0, 0.0])
    assert [cfg.noise(u) for u in (0, 5, 10, 25)] == pytest.approx([0.4, 0.25, 0.1, 0.1])
    assert cfg.beta(2) == pytest.approx(0.8) and cfg.noise(2) == pytest.approx(0.34)
    at_once = DistillConfig(anneal_updates=0, noise_start=0.4, noise_end=0.1)
    assert at_once.beta(0) == 0.0 and at_once.noise(0) == pytest.approx(0.1)
    assert DistillConfig().anneal_updates == 10_000  # the paper's
    assert DistillConfig().beta(5_000) == pytest.approx(0.5)
    # the learner follows its update counter
    algo = make(DistillConfig(num_steps=2, epochs=1, minibatch_size=4, anneal_updates=4,
                              noise_start=0.4, noise_end=0.0, dataset_size=0))
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(6):
        fake_rollout(algo, rng)
        stats = algo.update()
        seen += [stats["beta"], stats["noise"]]
    assert seen == pytest.approx([1.0, 0.4, 0.75, 0.3, 0.5, 0.2, 0.25, 0.1, 0.0, 0.0, 0.0, 0.0])
    assert algo.beta == 0.0 and stats["updates"] == 6.0


def test_beta_one_acts_with_each_envs_expert_mean_exactly():
    algo = make(DistillConfig(beta_start=1.0, anneal_updates=100))
    obs = np.random.default_rng(0).standard_normal((4, OBS_SIZE)).astype(np.float32)
    actions = algo.act(obs)
    flat, steps = algo.experts["flat"][0], algo.experts["steps"][0]
    with torch.no_grad():  # each expert is evaluated on the states of its task's envs
        np.testing.assert_array_equal(actions[[0, 2]], flat(torch.from_numpy(obs[[0, 2]])))
        np.testing.assert_array_equal(actions[[1, 3]], steps(torch.from_numpy(obs[[1, 3]])))
        # the two experts really differ, so the check above can fail
        assert not np.allclose(flat(torch.from_numpy(obs)).numpy(),
                               steps(torch.from_numpy(obs)).numpy(), atol=1e-2)
    assert algo.last_expert_mask.all()


def test_beta_zero_student_acts_with_the_configured_noise():
    n = 256
    tasks = ["flat", "steps"] * (n // 2)
    algo = make(DistillConfig(beta_start=0.0, beta_end=0.0, noise_start=0.3, noise_end=0.3),
                env_tasks=tasks)
    obs = np.random.default_rng(1).standard_normal((n, OBS_SIZE)).astype(np.float32)
    actions = algo.act(obs)
    assert not algo.last_expert_mask.any()
    with torch.no_grad():
        student = algo.policy(torch.from_numpy(obs)).numpy()
        expert, _ = algo.expert_labels(obs, algo.env_task_ids)
    assert not np.isclose(actions, expert.numpy(), atol=1e-3).all(axis=1).any()
    noise = actions - student
    assert abs(noise.mean()) < 0.02
    assert noise.std() == pytest.approx(0.3, rel=0.05)


def test_beta_half_mixes_per_env():
    n = 400
    algo = make(DistillConfig(beta_start=0.5, beta_end=0.5), env_tasks=["flat"] * n)
    obs = np.random.default_rng(2).standard_normal((n, OBS_SIZE)).astype(np.float32)
    actions = algo.act(obs)
    expert, _ = algo.expert_labels(obs, algo.env_task_ids)
    same = (actions == expert.numpy()).all(axis=1)
    np.testing.assert_array_equal(same, algo.last_expert_mask)
    assert 0.4 < same.mean() < 0.6


def test_acting_labels_skip_the_experts_values():
    n = 64
    algo = make(DistillConfig(), env_tasks=["flat", "steps"] * (n // 2))
    obs = np.random.default_rng(3).standard_normal((n, OBS_SIZE)).astype(np.float32)
    mean, value = algo.expert_labels(obs, algo.env_task_ids)
    mean_only, none = algo.expert_labels(obs, algo.env_task_ids, values=False)
    assert none is None and value.shape == (n,)
    assert torch.equal(mean, mean_only)  # the actions an expert acts with are unchanged


# --- experts -----------------------------------------------------------------------------------

def test_experts_stay_frozen():
    experts = {"flat": make_expert(1), "steps": make_expert(2)}
    before = {t: (snapshot(p), snapshot(v)) for t, (p, v) in experts.items()}
    algo = make(DistillConfig(num_steps=4, epochs=2, minibatch_size=8, anneal_updates=2,
                              loss="kl"), experts=experts)
    rng = np.random.default_rng(0)
    for _ in range(3):
        fake_rollout(algo, rng)
        algo.update()
    for task, (p, v) in experts.items():
        for module, old in zip((p, v), before[task]):
            new = module.state_dict()
            assert new.keys() == old.keys()
            for k in old:  # parameters and the normalisers' mean, var and count
                assert torch.equal(new[k], old[k]), (task, k)
            assert not module.training
            assert all(not q.requires_grad and q.grad is None for q in module.parameters())
    # while the student did learn and its normalisers did take in the states
    assert algo.policy.normalizer.count[0] == 3 * 4 * 4
    assert algo.value.normalizer.count[0] == 3 * 4 * 4


def test_an_expert_sharing_the_students_parameters_is_refused():
    policy, value = make_expert(1)
    with pytest.raises(ValueError, match="shares parameters"):
        Distill(policy, value, {"flat": (policy, value)}, ["flat"], DistillConfig(), 1)
    with pytest.raises(ValueError, match="no expert for"):
        Distill(*make_expert(3), {"flat": make_expert(1)}, ["gaps"], DistillConfig(), 1)


def test_labels_come_from_each_envs_task_expert():
    algo = make(DistillConfig(beta_start=0.5, beta_end=0.5), env_tasks=["flat", "steps"])
    rng = np.random.default_rng(3)
    fake_rollout(algo, rng, steps=6)
    data = algo.dataset
    assert len(data) == 12
    assert not data.expert_mean[:12].any()  # labelled at the update, in one batch per expert
    algo.label_gathered()
    obs = torch.from_numpy(data.obs[:12])
    np.testing.assert_array_equal(data.task[:12], [0, 1] * 6)
    with torch.no_grad():
        for row in range(12):
            task = "flat" if row % 2 == 0 else "steps"
            other = "steps" if task == "flat" else "flat"
            policy, value = algo.experts[task]
            mean = policy(obs[row:row + 1])[0]
            torch.testing.assert_close(torch.from_numpy(data.expert_mean[row]), mean,
                                       rtol=1e-6, atol=1e-6)
            torch.testing.assert_close(torch.tensor(data.expert_value[row]),
                                       value(obs[row:row + 1])[0], rtol=1e-6, atol=1e-6)
            wrong = algo.experts[other][0](obs[row:row + 1])[0]
            assert (torch.from_numpy(data.expert_mean[row]) - wrong).abs().max() > 1e-2


def test_a_routed_env_is_labelled_by_the_expert_of_the_ground_under_its_biped():
    experts = {"flat": make_expert(1), "steps": make_expert(2)}
    torch.manual_seed(100)
    algo = Distill(build_policy(TINY), build_value(TINY), experts, ["flat", "mixed", "mixed"],
                   DistillConfig(beta_start=1.0, anneal_updates=100), 3, seed=0,
                   routed=["mixed"])
    np.testing.assert_array_equal(algo.routed_envs, [False, True, True])
    obs = np.random.default_rng(4).standard_normal((3, OBS_SIZE)).astype(np.float32)
    with pytest.raises(RuntimeError, match="routed envs need a router"):
        algo.act(obs)
    under = [["flat", "steps", "flat"], ["flat", "flat", "steps"]]
    algo.router = lambda: under[len(algo.dataset) // 3]
    actions = []
    for _ in range(2):
        actions.append(algo.act(obs))
        algo.process_env_step(obs, np.zeros(3, np.float32), np.zeros(3, bool), np.zeros(3, bool),
                              {})
    # each state's task is the expert of its ground (env 0 keeps its own, whatever the router)
    np.testing.assert_array_equal(algo.dataset.task[:6], [0, 1, 0, 0, 0, 1])
    algo.label_gathered()
    with torch.no_grad():
        for row, name in enumerate(["flat", "steps", "flat", "flat", "flat", "steps"]):
            want = experts[name][0](torch.from_numpy(obs[row % 3:row % 3 + 1]))[0]
            torch.testing.assert_close(torch.from_numpy(algo.dataset.expert_mean[row]), want)
            # beta 1: each acted with the expert that labels it
            torch.testing.assert_close(torch.from_numpy(actions[row // 3][row % 3]), want)
    algo.router = lambda: ["flat", "gaps", "flat"]
    with pytest.raises(ValueError, match="env 1 is on 'gaps', which no expert knows"):
        algo.act(obs)


def test_a_routed_task_has_no_expert_of_its_own():
    experts = {"flat": make_expert(1), "steps": make_expert(2)}
    with pytest.raises(ValueError, match="routed tasks \\['steps'\\] are labelled"):
        Distill(*make_expert(3), experts, ["flat", "steps"], DistillConfig(), 2, routed=["steps"])
    with pytest.raises(ValueError, match="no expert for the task\\(s\\) \\['mixed'\\]"):
        Distill(*make_expert(3), experts, ["flat", "mixed"], DistillConfig(), 2)


# --- learning ----------------------------------------------------------------------------------

def test_student_distilled_from_two_experts_on_a_real_env_matches_each_on_its_task():
    tasks = ["flat"] * 4 + ["incline"] * 4
    env = BipedVectorEnv(len(tasks), EnvConfig(), terrains_per_env=tasks, seed=0)
    seen = [env.reset(seed=1)[0]]  # states for the experts' normalisers
    for _ in range(8):
        seen.append(env.step(np.zeros((len(tasks), ACTION_DIM), np.float32))[0])
    seen = np.concatenate(seen)
    experts = {"flat": make_expert(11, SIGHTED, norm_obs=seen),
               "incline": make_expert(12, SIGHTED, norm_obs=seen)}
    cfg = DistillConfig(num_steps=16, epochs=40, minibatch_size=64, lr=2e-3, anneal_updates=4,
                        dataset_size=1024, max_grad_norm=10.0)
    torch.manual_seed(5)
    student, critic = build_policy(SIGHTED), build_value(SIGHTED)
    initial = copy.deepcopy(student)
    algo = Distill(student, critic, experts, tasks, cfg, len(tasks), seed=0)
    assert env.terrains == tuple(tasks)
    try:
        obs, _ = env.reset(seed=0)
        for _ in range(4):
            while not algo.ready():
                obs_next, r, term, trunc, info = env.step(algo.act(obs))
                algo.process_env_step(obs_next, r, term, trunc, info)
                obs = obs_next
            stats = algo.update()
    finally:
        env.close()
    assert stats["grad_steps"] == 4 * 40 * 2 and len(algo.dataset) == 4 * 16 * 8
    assert set(stats) >= {"action_mse", "value_mse", "kl", "beta", "noise", "updates",
                          "action_mse_flat", "action_mse_incline"}
    data = algo.dataset
    obs_all = torch.from_numpy(data.obs[:len(data)])
    task = torch.from_numpy(data.task[:len(data)])
    with torch.no_grad():
        for k, name in enumerate(algo.tasks):
            other = algo.tasks[1 - k]
            s = obs_all[task == k]
            right = experts[name][0](s)
            wrong = experts[other][0](s)
            mse = float(((student(s) - right) ** 2).mean())
            mse0 = float(((initial(s) - right) ** 2).mean())
            mse_wrong = float(((student(s) - wrong) ** 2).mean())
            assert mse < 0.2 * mse0, (name, mse, mse0)
            assert mse < 0.5 * mse_wrong, (name, mse, mse_wrong)
            value_err = float(((critic(s) - experts[name][1](s)) ** 2).mean())
            assert value_err < float(experts[name][1](s).var()), name


def test_closed_form_kl_matches_torch():
    g = torch.Generator().manual_seed(0)
    mp, mq = torch.randn(5, 3, generator=g), torch.randn(5, 3, generator=g)
    sp, sq = torch.randn(5, 3, generator=g) * 0.5, torch.randn(5, 3, generator=g) * 0.5
    want = torch.distributions.kl_divergence(torch.distributions.Normal(mp, sp.exp()),
                                             torch.distributions.Normal(mq, sq.exp()))
    torch.testing.assert_close(gaussian_kl(mp, sp, mq, sq), want)
    assert float(gaussian_kl(mp, sp, mp, sp).abs().max()) < 1e-6


def test_kl_loss_reduces_the_kl_and_trains_the_std():
    experts = {"flat": make_expert(1, log_std=-0.3), "steps": make_expert(2, log_std=-0.3)}
    algo = make(DistillConfig(num_steps=8, epochs=20, minibatch_size=16, lr=3e-3, loss="kl",
                              dataset_size=0), experts=experts)
    rng = np.random.default_rng(0)
    first = last = None
    for i in range(5):
        fake_rollout(algo, rng)
        stats = algo.update()
        first = stats["kl"] if i == 0 else first
        last = stats["kl"]
    assert last < 0.3 * first, (first, last)
    # pulled from -1.0 towards the experts' -0.3
    assert float(algo.policy.log_std.detach().mean()) > -0.9


def test_mse_variant_does_not_touch_the_std():
    algo = make(DistillConfig(num_steps=4, epochs=3, minibatch_size=8))
    fake_rollout(algo, np.random.default_rng(0))
    stats = algo.update()
    assert torch.equal(algo.policy.log_std, torch.full((ACTION_DIM,), -1.0))
    assert np.isfinite(stats["kl"]) and stats["action_mse"] > 0


def test_bfloat16_update_moves_the_student_as_the_float32_update_does():
    """The same rollout and labels, updated once each way from the same student: bfloat16
    products change the step a little (not bit for bit) and not its direction."""
    steps = {}
    for dtype in ("float32", "bfloat16"):
        algo = make(DistillConfig(num_steps=8, epochs=3, minibatch_size=16, lr=1e-3,
                                  update_dtype=dtype, dataset_size=0), student_cfg=SIGHTED)
        fake_rollout(algo, np.random.default_rng(0))
        before = torch.cat([p.detach().flatten().clone() for p in algo.policy.parameters()])
        stats = algo.update()
        after = torch.cat([p.detach().flatten() for p in algo.policy.parameters()])
        steps[dtype] = after - before
        assert np.isfinite(stats["loss"])
    full, half = steps["float32"], steps["bfloat16"]
    assert not torch.equal(full, half)
    cosine = float(full @ half / (full.norm() * half.norm()))
    assert cosine > 0.95, cosine
    assert float(half.norm() / full.norm()) == pytest.approx(1.0, abs=0.1)


def test_a_critic_not_distilled_leaves_the_policy_bit_for_bit_and_the_critic_as_it_started():
    """``value_coef: 0`` skips the critic's labels, passes and normaliser: the policy's weights
    and normaliser after two updates are those of ``value_coef: 1`` to the last bit (the same
    rollouts, the same minibatches), and the critic's are its starting ones."""
    students = {}
    for coef in (1.0, 0.0):
        algo = make(DistillConfig(num_steps=8, epochs=3, minibatch_size=16, lr=1e-3,
                                  value_coef=coef), student_cfg=SIGHTED)
        critic = snapshot(algo.value)
        rng = np.random.default_rng(0)
        for _ in range(2):
            fake_rollout(algo, rng)
            stats = algo.update()
        assert np.isfinite(stats["loss"]) and stats["action_mse"] > 0
        students[coef] = snapshot(algo.policy), snapshot(algo.value), stats, critic
    (pol1, val1, stats1, start1), (pol0, val0, stats0, start0) = students[1.0], students[0.0]
    for k in pol1:
        assert torch.equal(pol1[k], pol0[k]), k
    for k in start0:
        assert torch.equal(val0[k], start0[k]), k
    assert any(not torch.equal(val1[k], start1[k]) for k in start1)  # distilled, it moved
    assert stats1["action_mse"] == stats0["action_mse"]
    assert np.isfinite(stats1["value_mse"]) and np.isnan(stats0["value_mse"])
    assert stats0["loss"] == stats0["action_mse"]  # the policy's loss alone


# --- the dataset -------------------------------------------------------------------------------

def test_dataset_aggregates_the_newest_states_and_latest_rollout_mode_clears():
    algo = make(DistillConfig(num_steps=2, epochs=1, minibatch_size=4, dataset_size=20))
    rng = np.random.default_rng(0)
    gathered = []
    for _ in range(4):
        for _ in range(2):
            obs = rng.standard_normal((4, OBS_SIZE)).astype(np.float32)
            gathered.append(obs)
            algo.act(obs)
            algo.process_env_step(obs, np.zeros(4), np.zeros(4, bool), np.zeros(4, bool), {})
        stats = algo.update()
    assert len(algo.dataset) == 20 and stats["dataset_size"] == 20.0
    newest = np.concatenate(gathered)[-20:]
    np.testing.assert_array_equal(algo.dataset.obs[algo.dataset.newest(20)], newest)

    latest = make(DistillConfig(num_steps=2, epochs=1, minibatch_size=4, dataset_size=0))
    fake_rollout(latest, rng)
    assert len(latest.dataset) == 8
    latest.update()
    assert len(latest.dataset) == 0
    with pytest.raises(ValueError, match="distill.dataset_size"):
        make(DistillConfig(num_steps=8, dataset_size=16))  # 4 envs x 8 steps do not fit


# --- persistence -------------------------------------------------------------------------------

def test_state_dict_round_trip_reproduces_the_next_update_exactly():
    cfg = DistillConfig(num_steps=4, epochs=2, minibatch_size=8, anneal_updates=6,
                        dataset_size=40)
    algo = make(cfg, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(2):
        fake_rollout(algo, rng)
        algo.update()
    fake_rollout(algo, rng, steps=1)  # mid-rollout
    buf = io.BytesIO()
    torch.save(algo.state_dict(), buf)
    buf.seek(0)
    state = torch.load(buf, weights_only=True)

    other = make(cfg, seed=7)  # other student weights, other RNG seed
    other.load_state_dict(state)
    obs_seq = [rng.standard_normal((4, OBS_SIZE)).astype(np.float32) for _ in range(3)]
    results = []
    for learner in (algo, other):
        acts = []
        for obs in obs_seq:
            acts.append(learner.act(obs))
            learner.process_env_step(obs, np.zeros(4), np.zeros(4, bool), np.zeros(4, bool), {})
        assert learner.ready()
        results.append((acts, learner.update(), snapshot(learner.policy),
                        snapshot(learner.value)))
    (a1, s1, p1, v1), (a2, s2, p2, v2) = results
    for x, y in zip(a1, a2):
        np.testing.assert_array_equal(x, y)
    assert s1 == s2
    for k in p1:
        assert torch.equal(p1[k], p2[k]), k
    for k in v1:
        assert torch.equal(v1[k], v2[k]), k
    assert "experts" not in state


# --- config ------------------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [
    ("num_steps", 0), ("epochs", 0), ("minibatch_size", 2.5), ("lr", 0.0),
    ("beta_start", 1.5), ("beta_end", -0.1), ("anneal_updates", -1), ("noise_start", -0.1),
    ("noise_end", float("nan")), ("loss", "huber"), ("value_coef", -1.0),
    ("dataset_size", -5), ("max_grad_norm", -1.0), ("update_dtype", "float16"),
])
def test_config_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=f"distill.{field}"):
        DistillConfig(**{field: value})


def test_learning_rate_decays_linearly_to_zero_when_asked():
    cfg = DistillConfig(lr=4e-4, lr_decay_updates=4)
    assert [cfg.lr_at(u) for u in (0, 1, 2, 3, 4, 9)] == pytest.approx(
        [4e-4, 3e-4, 2e-4, 1e-4, 0.0, 0.0])
    assert DistillConfig(lr=4e-4).lr_at(1000) == 4e-4  # constant by default
    algo = make(DistillConfig(num_steps=2, epochs=1, minibatch_size=4, lr=4e-4,
                              lr_decay_updates=2, dataset_size=0))
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(3):
        fake_rollout(algo, rng)
        before = snapshot(algo.policy)
        seen.append(algo.update()["lr"])
    assert seen == pytest.approx([4e-4, 2e-4, 0.0])
    after = snapshot(algo.policy)  # a zero rate moves no weight (the normaliser still learns)
    assert all(torch.equal(before[k], after[k]) for k in before if "normalizer" not in k)
    with pytest.raises(ValueError, match="distill.lr_decay_updates"):
        DistillConfig(lr_decay_updates=-1)
