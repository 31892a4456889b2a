"""Pure functions for returns, advantages and losses (no state, no side effects).

Conventions: arrays are time-major ``(T, N)``. ``terminated[t]`` marks a step after which the
episode ended in a terminal state (no bootstrap); ``ended[t]`` marks any episode end (terminated
or truncated). ``next_values[t]`` is the value of the state after step t: of the next observation
within an episode, of the episode's last observation where it was truncated (same-step autoreset
hands that in ``info["final_obs"]``); it is ignored where the episode terminated.
"""

from __future__ import annotations

import torch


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


def explained_variance(predicted: torch.Tensor, target: torch.Tensor) -> float:
    """1 - Var[target - predicted] / Var[target] (1 is perfect, 0 no better than a constant)."""
    var = target.var()
    if var <= 0:
        return float("nan")
    return float(1.0 - (target - predicted).var() / var)
