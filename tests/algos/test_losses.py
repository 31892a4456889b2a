"""The pure loss and return functions of plaid.algos.losses against hand-computed values."""

from __future__ import annotations

import math

import pytest
import torch

from plaid.algos import losses

F = torch.float64


def t(x) -> torch.Tensor:
    return torch.tensor(x, dtype=F)


def b(x) -> torch.Tensor:
    return torch.tensor(x, dtype=torch.bool)


# --- gae -----------------------------------------------------------------------------------------
#
# A 3-step, 2-env example, time-major (T=3, N=2), gamma = lam = 0.5 (so gamma * lam = 0.25):
#
#   env 0: r = [1, 2, 3], V = [1, 2, 4], V(s') = [2, 4, 8]   (V(s'_t) = V_{t+1} within the episode)
#   env 1: r = [0, 1, 0], V = [2, 2, 2], V(s') = [2, 2, 2]
#
# delta_t = r_t + gamma * (1 - term_t) * V(s'_t) - V(s_t)
#   env 0: d0 = 1 + 0.5*2 - 1 = 1,   d1 = 2 + 0.5*4 - 2 = 2,   d2 = 3 + 0.5*8 - 4 = 3
#   env 1: d0 = 0 + 0.5*2 - 2 = -1,  d1 = 1 + 0.5*2 - 2 = 0,   d2 = 0 + 0.5*2 - 2 = -1
# A_t = d_t + 0.25 * (1 - ended_t) * A_{t+1}, from the back:
#   env 0: A2 = 3, A1 = 2 + 0.25*3 = 2.75, A0 = 1 + 0.25*2.75 = 1.6875
#   env 1: A2 = -1, A1 = 0 + 0.25*(-1) = -0.25, A0 = -1 + 0.25*(-0.25) = -1.0625
# returns = A + V:
#   env 0: [2.6875, 4.75, 7], env 1: [-1.0625 + 2, -0.25 + 2, -1 + 2] = [0.9375, 1.75, 1]

REWARDS = t([[1, 0], [2, 1], [3, 0]])
VALUES = t([[1, 2], [2, 2], [4, 2]])
NEXT_VALUES = t([[2, 2], [4, 2], [8, 2]])
NONE = b([[False, False]] * 3)
G = LAM = 0.5


def test_gae_without_episode_ends():
    adv, ret = losses.gae(REWARDS, VALUES, NEXT_VALUES, NONE, NONE, G, LAM)
    torch.testing.assert_close(adv, t([[1.6875, -1.0625], [2.75, -0.25], [3.0, -1.0]]))
    torch.testing.assert_close(ret, t([[2.6875, 0.9375], [4.75, 1.75], [7.0, 1.0]]))


def test_gae_terminated_step_neither_bootstraps_nor_recurses():
    # env 0 terminates at t = 1. V(s'_1) is the reset state's value, set to 100 here to show it
    # is ignored: d1 = 2 + 0 - 2 = 0; the recursion is cut: A1 = d1 = 0; A0 = 1 + 0.25*0 = 1;
    # A2 = 3 (the next episode) is unchanged. Env 1 is untouched.
    nv = NEXT_VALUES.clone()
    nv[1, 0] = 100.0
    term = NONE.clone()
    term[1, 0] = True
    adv, ret = losses.gae(REWARDS, VALUES, nv, term, term.clone(), G, LAM)
    torch.testing.assert_close(adv, t([[1.0, -1.0625], [0.0, -0.25], [3.0, -1.0]]))
    torch.testing.assert_close(ret, adv + VALUES)


def test_gae_truncated_step_bootstraps_from_next_values_and_cuts_the_recursion():
    # env 0 is truncated at t = 1; next_values[1] holds the value of the episode's last state
    # (from info["final_obs"]), here 6: d1 = 2 + 0.5*6 - 2 = 3; A1 = d1 = 3 (no A2 term);
    # A0 = 1 + 0.25*3 = 1.75; A2 = 3.
    nv = NEXT_VALUES.clone()
    nv[1, 0] = 6.0
    ended = NONE.clone()
    ended[1, 0] = True
    adv, ret = losses.gae(REWARDS, VALUES, nv, NONE, ended, G, LAM)
    torch.testing.assert_close(adv, t([[1.75, -1.0625], [3.0, -0.25], [3.0, -1.0]]))
    torch.testing.assert_close(ret, adv + VALUES)


def test_gae_two_ends_in_one_env_and_last_step_end():
    # env 1 truncated at t=0 (V(s'_0) := 4) and terminated at t=2:
    #   d0 = 0 + 0.5*4 - 2 = 0, d1 = 1 + 0.5*2 - 2 = 0, d2 = 0 + 0 - 2 = -2
    #   A2 = -2, A1 = 0 + 0.25*(-2) = -0.5, A0 = d0 = 0 (cut at t=0)
    nv = NEXT_VALUES.clone()
    nv[0, 1] = 4.0
    term = NONE.clone()
    term[2, 1] = True
    ended = term.clone()
    ended[0, 1] = True
    adv, _ = losses.gae(REWARDS, VALUES, nv, term, ended, G, LAM)
    torch.testing.assert_close(adv[:, 1], t([0.0, -0.5, -2.0]))
    torch.testing.assert_close(adv[:, 0], t([1.6875, 2.75, 3.0]))  # env 0 unaffected


def _rollout(seed: int, T: int = 7, N: int = 3):
    g = torch.Generator().manual_seed(seed)
    rewards = torch.rand(T, N, generator=g, dtype=F)
    values = torch.randn(T, N, generator=g, dtype=F)
    next_values = torch.cat([values[1:], torch.randn(1, N, generator=g, dtype=F)])
    terminated = torch.zeros(T, N, dtype=torch.bool)
    terminated[2, 0] = True
    terminated[4, 2] = True
    terminated[T - 1] = True  # every episode ends in the rollout: Monte-Carlo returns exist
    return rewards, values, next_values, terminated


def test_gae_with_gamma_and_lambda_one_is_monte_carlo_return_minus_value():
    rewards, values, next_values, terminated = _rollout(0)
    T, N = rewards.shape
    adv, ret = losses.gae(rewards, values, next_values, terminated, terminated, 1.0, 1.0)
    mc = torch.zeros(T, N, dtype=F)
    for n in range(N):
        acc = 0.0
        for s in range(T - 1, -1, -1):
            acc = rewards[s, n] + (0.0 if terminated[s, n] else acc)
            mc[s, n] = acc
    torch.testing.assert_close(ret, mc)
    torch.testing.assert_close(adv, mc - values)


def test_gae_with_lambda_zero_is_the_one_step_td_error():
    rewards, values, next_values, terminated = _rollout(1)
    ended = terminated.clone()
    ended[3, 1] = True  # a truncation: lam = 0 makes it no different from any other step
    adv, ret = losses.gae(rewards, values, next_values, terminated, ended, 0.9, 0.0)
    targets = losses.td0_targets(rewards, next_values, terminated, 0.9)
    torch.testing.assert_close(adv, targets - values)
    torch.testing.assert_close(ret, targets)


def test_gae_does_not_modify_its_inputs():
    args = [x.clone() for x in (REWARDS, VALUES, NEXT_VALUES)]
    losses.gae(*args, NONE, NONE, G, LAM)
    for a, ref in zip(args, (REWARDS, VALUES, NEXT_VALUES)):
        assert torch.equal(a, ref)


# --- td0_targets ---------------------------------------------------------------------------------


def test_td0_targets_by_hand():
    # gamma 0.5: [1 + 0.5*4, 2 + 0 (terminated)] = [3, 2]
    out = losses.td0_targets(t([1, 2]), t([4, 6]), b([False, True]), 0.5)
    torch.testing.assert_close(out, t([3.0, 2.0]))


# --- ppo_policy_loss -----------------------------------------------------------------------------
#
# clip 0.2, five samples (ratio, advantage):
#   s0 (1.5, +1): unclipped 1.5,  clipped 1.2*1 = 1.2   -> min 1.2   (clipped: no gradient)
#   s1 (1.5, -1): unclipped -1.5, clipped -1.2          -> min -1.5  (unclipped: gradient)
#   s2 (0.5, +1): unclipped 0.5,  clipped 0.8           -> min 0.5   (unclipped: gradient)
#   s3 (0.5, -1): unclipped -0.5, clipped -0.8          -> min -0.8  (clipped: no gradient)
#   s4 (1.1, +2): inside the range                      -> min 2.2
# loss = -(1.2 - 1.5 + 0.5 - 0.8 + 2.2) / 5 = -1.6 / 5 = -0.32
# clip_fraction: |r - 1| > 0.2 for s0..s3 -> 4/5 = 0.8
# approx_kl = mean((r - 1) - log r):
#   s0, s1: 0.5 - ln 1.5 = 0.0945349;  s2, s3: -0.5 - ln 0.5 = 0.1931472
#   s4: 0.1 - ln 1.1 = 0.0046898
#   = (2*0.0945349 + 2*0.1931472 + 0.0046898) / 5 = 0.1160108
# d loss / d log_prob_i = -r_i A_i / 5 where unclipped, 0 where clipped:
#   [0, -1.5*(-1)/5, -0.5*1/5, 0, -1.1*2/5] = [0, 0.3, -0.1, 0, -0.44]

RATIOS = [1.5, 1.5, 0.5, 0.5, 1.1]
ADVS = [1.0, -1.0, 1.0, -1.0, 2.0]
OLD = [-1.0, -2.0, -0.5, 0.0, -3.0]


def _policy_inputs():
    old = t(OLD)
    log_prob = (old + torch.log(t(RATIOS))).requires_grad_(True)
    return log_prob, old, t(ADVS)


def test_ppo_policy_loss_values_and_diagnostics():
    log_prob, old, adv = _policy_inputs()
    loss, stats = losses.ppo_policy_loss(log_prob, old, adv, 0.2)
    assert loss.item() == pytest.approx(-0.32, abs=1e-12)
    assert stats["clip_fraction"].item() == pytest.approx(0.8)
    kl = ((0.5 - math.log(1.5)) * 2 + (-0.5 - math.log(0.5)) * 2 + (0.1 - math.log(1.1))) / 5
    assert stats["approx_kl"].item() == pytest.approx(kl, abs=1e-12)
    assert stats["approx_kl"].item() == pytest.approx(0.1160108, abs=1e-7)
    assert not stats["approx_kl"].requires_grad and not stats["clip_fraction"].requires_grad


def test_ppo_policy_loss_gradient_vanishes_only_where_the_clip_binds():
    log_prob, old, adv = _policy_inputs()
    loss, _ = losses.ppo_policy_loss(log_prob, old, adv, 0.2)
    loss.backward()
    torch.testing.assert_close(log_prob.grad, t([0.0, 0.3, -0.1, 0.0, -0.44]))


def test_ppo_policy_loss_at_ratio_one_is_minus_mean_advantage_with_zero_kl():
    old = t([-1.0, -2.0, 0.3])
    adv = t([1.0, -3.0, 0.5])
    loss, stats = losses.ppo_policy_loss(old.clone(), old, adv, 0.2)
    assert loss.item() == pytest.approx(-(1.0 - 3.0 + 0.5) / 3)
    assert stats["approx_kl"].item() == 0.0
    assert stats["clip_fraction"].item() == 0.0


# --- value_loss ----------------------------------------------------------------------------------


def test_value_loss_unclipped():
    # squared errors [1, 0, 9] -> 0.5 * 10/3
    v, ret = t([1, 2, 3]), t([2, 2, 0])
    assert losses.value_loss(v, ret).item() == pytest.approx(0.5 * 10 / 3)
    # a clip without old values, or old values without a clip, is the plain loss
    assert losses.value_loss(v, ret, None, 0.5).item() == pytest.approx(0.5 * 10 / 3)
    assert losses.value_loss(v, ret, t([0, 0, 0]), None).item() == pytest.approx(0.5 * 10 / 3)


def test_value_loss_clipped_takes_the_larger_error():
    # clip 0.5, old values [0, 2.2, 4]:
    #   s0: clipped = 0 + clamp(1, +-0.5) = 0.5 -> (0.5-2)^2 = 2.25  vs unclipped 1 -> 2.25
    #   s1: clipped = 2.2 + clamp(-0.2) = 2.0   -> 0                 vs 0          -> 0
    #   s2: clipped = 4 + clamp(-1) = 3.5       -> 3.5^2 = 12.25     vs 9          -> 12.25
    #   0.5 * (2.25 + 0 + 12.25) / 3 = 2.416667
    v = t([1, 2, 3]).requires_grad_(True)
    loss = losses.value_loss(v, t([2, 2, 0]), t([0, 2.2, 4]), 0.5)
    assert loss.item() == pytest.approx(0.5 * 14.5 / 3)
    loss.backward()
    # s0 and s2 take the clipped branch (no gradient to v), s1's errors are both 0
    torch.testing.assert_close(v.grad, t([0.0, 0.0, 0.0]))


def test_value_loss_clipped_equals_unclipped_inside_the_range():
    v, ret, old = t([1.0, 2.0]), t([3.0, -1.0]), t([0.9, 2.1])
    assert losses.value_loss(v, ret, old, 0.5).item() == pytest.approx(
        losses.value_loss(v, ret).item())


# --- ptd_actor_loss ------------------------------------------------------------------------------


def test_ptd_actor_loss_masks_to_exploratory_positive_td_samples():
    mean = t([[0.0, 0.0], [1.0, 1.0], [5.0, 5.0], [7.0, 7.0], [9.0, 9.0]]).requires_grad_(True)
    actions = t([[1.0, 2.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    td = t([1.0, 2.0, -1.0, 3.0, 0.0])  # td == 0 does not count as positive
    explored = b([True, True, True, False, True])
    # qualifying: s0 (0.5 * (1 + 4) = 2.5) and s1 (0.5 * (0 + 1) = 0.5) -> (2.5 + 0.5) / 2 = 1.5
    loss = losses.ptd_actor_loss(mean, actions, td, explored)
    assert loss.item() == pytest.approx(1.5)
    loss.backward()
    # d/d mean = (mean - action) / 2 on qualifying rows, 0 elsewhere
    torch.testing.assert_close(mean.grad, t([[-0.5, -1.0], [0.0, 0.5], [0, 0], [0, 0], [0, 0]]))


def test_ptd_actor_loss_is_zero_when_nothing_qualifies():
    mean = torch.randn(4, 3, dtype=F, requires_grad=True)
    actions = torch.randn(4, 3, dtype=F)
    for td, explored in ((t([-1.0, -2.0, 0.0, -0.1]), b([True] * 4)),
                         (t([1.0, 2.0, 3.0, 4.0]), b([False] * 4))):
        loss = losses.ptd_actor_loss(mean, actions, td, explored)
        assert loss.item() == 0.0
        loss.backward()
        assert torch.isfinite(mean.grad).all() and (mean.grad == 0).all()
        mean.grad = None


# --- ptd_critic_loss -----------------------------------------------------------------------------


def test_ptd_critic_loss_by_hand():
    values = t([1.0, 2.0, 0.0]).requires_grad_(True)
    targets = t([2.0, 0.0, 0.0])
    # V - target = [-1, 2, 0]: 0.5 * (1 + 4 + 0) / 3 = 5/6; TD errors target - V = [1, -2, 0]
    loss, td = losses.ptd_critic_loss(values, targets)
    assert loss.item() == pytest.approx(5.0 / 6.0)
    torch.testing.assert_close(td, t([1.0, -2.0, 0.0]))
    assert not td.requires_grad  # the actor's mask carries no gradient
    loss.backward()
    # d/dV = (V - target) / n
    torch.testing.assert_close(values.grad, t([-1.0, 2.0, 0.0]) / 3.0)


# --- gaussian_kl ---------------------------------------------------------------------------------


def test_gaussian_kl_by_hand():
    # KL(N(0, 1) || N(1, 2^2)) = log(2/1) + (1 + (0 - 1)^2) / (2 * 4) - 1/2 = ln 2 - 0.25
    # KL(N(1, 2^2) || N(0, 1)) = log(1/2) + (4 + 1) / 2 - 1/2 = 2 - ln 2
    ln2 = math.log(2.0)
    got = losses.gaussian_kl(t([0.0, 1.0]), t([0.0, ln2]), t([1.0, 0.0]), t([ln2, 0.0]))
    torch.testing.assert_close(got, t([ln2 - 0.25, 2.0 - ln2]))
    # of a distribution with itself: 0
    assert losses.gaussian_kl(t([3.0]), t([-1.0]), t([3.0]), t([-1.0])).item() == pytest.approx(0)


# --- distill_loss --------------------------------------------------------------------------------
#
# Two samples, two action dimensions. Student means [[0, 1], [2, 0]] with std 2 (log_std ln 2),
# expert means [[1, 1], [0, 0]] with std 1; student values [1, 3], expert values [0, 1].
#   squared action errors [[1, 0], [4, 0]]: action_mse = 5/4, per sample [0.5, 2]
#   KL(expert || student) per dimension = ln 2 + (1 + d^2) / 8 - 1/2:
#     sample 0 (d = 1, 0): (ln 2 - 1/4) + (ln 2 - 3/8) = 2 ln 2 - 5/8
#     sample 1 (d = 2, 0): (ln 2 + 1/8) + (ln 2 - 3/8) = 2 ln 2 - 1/4
#     mean over samples: 2 ln 2 - 7/16
#   value_mse = (1 + 4) / 2 = 5/2; with value_coef 0.5 the value term is 5/4


def _distill_inputs():
    ln2 = math.log(2.0)
    mean = t([[0.0, 1.0], [2.0, 0.0]]).requires_grad_(True)
    return dict(mean=mean, log_std=t([[ln2, ln2], [ln2, ln2]]), value=t([1.0, 3.0]),
                expert_mean=t([[1.0, 1.0], [0.0, 0.0]]), expert_log_std=t([[0.0, 0.0]] * 2),
                expert_value=t([0.0, 1.0]))


def test_distill_loss_by_hand():
    ln2 = math.log(2.0)
    out = losses.distill_loss(**_distill_inputs(), policy_loss="mse", value_coef=0.5)
    assert out["action_mse"].item() == pytest.approx(1.25)
    assert out["kl"].item() == pytest.approx(2 * ln2 - 7 / 16)
    assert out["value_mse"].item() == pytest.approx(2.5)
    assert out["loss"].item() == pytest.approx(1.25 + 1.25)
    torch.testing.assert_close(out["sq_per_sample"], t([0.5, 2.0]))
    assert not out["sq_per_sample"].requires_grad
    kl = losses.distill_loss(**_distill_inputs(), policy_loss="kl", value_coef=0.5)
    assert kl["loss"].item() == pytest.approx(2 * ln2 - 7 / 16 + 1.25)
    # without a critic's values: the policy's loss alone, and no value_mse
    bare = losses.distill_loss(**{**_distill_inputs(), "value": None, "expert_value": None},
                               policy_loss="mse", value_coef=0.5)
    assert bare["loss"].item() == pytest.approx(1.25) and "value_mse" not in bare


def test_distill_loss_gradients_follow_the_chosen_policy_loss():
    inputs = _distill_inputs()
    losses.distill_loss(**inputs, policy_loss="mse")["loss"].backward()
    # d action_mse / d mean = 2 (mean - expert) / 4 = [[-0.5, 0], [1, 0]]
    torch.testing.assert_close(inputs["mean"].grad, t([[-0.5, 0.0], [1.0, 0.0]]))
    inputs = _distill_inputs()
    losses.distill_loss(**inputs, policy_loss="kl")["loss"].backward()
    # d KL / d mean_student = (mean - expert) / std^2, averaged over the 2 samples
    torch.testing.assert_close(inputs["mean"].grad, t([[-0.125, 0.0], [0.25, 0.0]]))


def test_distill_loss_refuses_an_unknown_policy_loss():
    with pytest.raises(ValueError, match="policy_loss 'l1'"):
        losses.distill_loss(**_distill_inputs(), policy_loss="l1")


# --- explained_variance --------------------------------------------------------------------------


def test_explained_variance():
    target = t([1, 2, 3, 4])
    assert losses.explained_variance(target.clone(), target) == pytest.approx(1.0)
    # a constant prediction at the mean explains nothing
    assert losses.explained_variance(torch.full((4,), 2.5, dtype=F), target) == pytest.approx(0.0)
    # residual [0, 0, 0, -1]: var (ddof 1) = 0.75/3 = 0.25; var(target) = 5/3 -> 1 - 0.15 = 0.85
    assert losses.explained_variance(t([1, 2, 3, 5]), target) == pytest.approx(0.85)
    # worse than a constant is negative
    assert losses.explained_variance(-target, target) < 0
    assert isinstance(losses.explained_variance(target, target), float)


def test_explained_variance_of_a_constant_target_is_nan():
    assert math.isnan(losses.explained_variance(t([1, 2, 3]), t([2, 2, 2])))
