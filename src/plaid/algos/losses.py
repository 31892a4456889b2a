"""Pure functions for returns, advantages and losses (no state, no side effects).

Conventions: arrays are time-major ``(T, N)``. ``terminated[t]`` marks a step after which the
episode ended in a terminal state (no bootstrap); ``ended[t]`` marks any episode end (terminated
or truncated). ``next_values[t]`` is the value of the state after step t: of the next observation
within an episode, of the episode's last observation where it was truncated (same-step autoreset
hands that in ``info["final_obs"]``); it is ignored where the episode terminated.
"""

from __future__ import annotations

import torch
from torch import Tensor

from plaid.algos.config import LOSSES


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    next_values: torch.Tensor,
    terminated: torch.Tensor,
    ended: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimates and returns (advantages + values), both ``(T, N)``.

    ``delta_t = r_t + gamma * (1 - terminated_t) * V(s'_t) - V(s_t)`` and
    ``A_t = delta_t + gamma * lam * (1 - ended_t) * A_{t+1}``: the recursion never crosses the end
    of an episode, and a truncated episode bootstraps from the value of its last state.
    """
    not_term = 1.0 - terminated.float()
    not_end = 1.0 - ended.float()
    deltas = rewards + gamma * not_term * next_values - values
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[0])
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = deltas[t] + gamma * lam * not_end[t] * running
        adv[t] = running
    return adv, adv + values


def td0_targets(rewards: torch.Tensor, next_values: torch.Tensor, terminated: torch.Tensor,
                gamma: float) -> torch.Tensor:
    """One-step TD targets ``r + gamma * (1 - terminated) * V(s')``."""
    return rewards + gamma * (1.0 - terminated.float()) * next_values


def ppo_policy_loss(
    log_prob: torch.Tensor, old_log_prob: torch.Tensor, advantages: torch.Tensor, clip: float
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The clipped surrogate objective (to minimise), with its diagnostics.

    ``approx_kl`` is the low-variance estimator ``E[(r - 1) - log r]`` of KL(old || new).
    """
    log_ratio = log_prob - old_log_prob
    ratio = torch.exp(log_ratio)
    unclipped = ratio * advantages
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages
    loss = -torch.min(unclipped, clipped).mean()
    with torch.no_grad():
        stats = {
            "approx_kl": ((ratio - 1.0) - log_ratio).mean(),
            "clip_fraction": ((ratio - 1.0).abs() > clip).float().mean(),
        }
    return loss, stats


def value_loss(values: torch.Tensor, returns: torch.Tensor, old_values: torch.Tensor | None = None,
               clip: float | None = None) -> torch.Tensor:
    """Mean squared error to the returns; with ``clip``, PPO's clipped value loss."""
    loss = (values - returns) ** 2
    if clip is not None and old_values is not None:
        clipped = old_values + torch.clamp(values - old_values, -clip, clip)
        loss = torch.max(loss, (clipped - returns) ** 2)
    return 0.5 * loss.mean()


def ptd_actor_loss(mean: torch.Tensor, actions: torch.Tensor, td_error: torch.Tensor,
                   explored: torch.Tensor) -> torch.Tensor:
    """Positive temporal difference (CACLA): move the mean towards the taken action, only where
    the action was exploratory and its TD error positive. Zero when no sample qualifies.

    Mean over the qualifying samples of ``0.5 * ||mean - action||^2``.
    """
    mask = (explored & (td_error > 0)).float()
    per_sample = 0.5 * ((mean - actions) ** 2).sum(dim=-1)
    return (per_sample * mask).sum() / mask.sum().clamp(min=1.0)


def ptd_critic_loss(values: Tensor, targets: Tensor) -> tuple[Tensor, Tensor]:
    """PTD's critic loss, the TD(0) regression ``0.5 * mean((V(s) - target)^2)`` onto targets
    computed without gradient (semi-gradient TD), and the TD errors ``target - V(s)`` (detached),
    which also choose the samples the actor learns from."""
    return value_loss(values, targets), (targets - values).detach()


def gaussian_kl(mean_p: Tensor, log_std_p: Tensor, mean_q: Tensor, log_std_q: Tensor) -> Tensor:
    """``KL(N(mean_p, std_p^2) || N(mean_q, std_q^2))`` per dimension (broadcasting):

    ``log(std_q / std_p) + (std_p^2 + (mean_p - mean_q)^2) / (2 std_q^2) - 1/2``.
    Sum over the last dimension for a diagonal Gaussian.
    """
    var_p = torch.exp(2.0 * log_std_p)
    var_q = torch.exp(2.0 * log_std_q)
    return log_std_q - log_std_p + (var_p + (mean_p - mean_q) ** 2) / (2.0 * var_q) - 0.5


def distill_loss(mean: Tensor, log_std: Tensor, value: Tensor | None, expert_mean: Tensor,
                 expert_log_std: Tensor, expert_value: Tensor | None, policy_loss: str = "mse",
                 value_coef: float = 1.0) -> dict[str, Tensor]:
    """The student's distillation losses on a minibatch: student ``mean``, ``log_std``
    ``(n, action_dim)`` and ``value`` ``(n,)`` against its experts' labels. Without a
    ``value`` (a critic that is not distilled) there is no ``value_mse`` and ``loss`` is the
    policy's alone.

    * ``action_mse``: ``mean((mean - expert_mean)^2)`` over samples and action dimensions;
    * ``kl``: ``KL(expert || student)`` of the two diagonal Gaussians, summed over the action
      dimensions and averaged over the samples;
    * ``value_mse``: ``mean((value - expert_value)^2)``;
    * ``loss`` (to minimise): ``action_mse`` (``policy_loss="mse"``) or ``kl`` (``"kl"``), plus
      ``value_coef * value_mse``;
    * ``sq_per_sample``: each sample's mean squared action error ``(n,)``, detached.
    """
    if policy_loss not in LOSSES:
        raise ValueError(f"policy_loss {policy_loss!r} is not one of {LOSSES}")
    sq = (mean - expert_mean) ** 2
    action_mse = sq.mean()
    kl = gaussian_kl(expert_mean, expert_log_std, mean, log_std).sum(-1).mean()
    policy = action_mse if policy_loss == "mse" else kl
    out = {"loss": policy, "action_mse": action_mse, "kl": kl,
           "sq_per_sample": sq.detach().mean(-1)}
    if value is not None:
        out["value_mse"] = ((value - expert_value) ** 2).mean()
        out["loss"] = policy + value_coef * out["value_mse"]
    return out


def explained_variance(predicted: torch.Tensor, target: torch.Tensor) -> float:
    """1 - Var[target - predicted] / Var[target] (1 is perfect, 0 no better than a constant)."""
    var = target.var()
    if var <= 0:
        return float("nan")
    return float(1.0 - (target - predicted).var() / var)
