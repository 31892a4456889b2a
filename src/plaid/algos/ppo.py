"""Proximal policy optimisation: GAE, the clipped objective, a value loss, KL safeguards.

Rollouts of ``num_steps`` per env are gathered into time-major buffers. Before each update the
observation normalisers take in the rollout, and the rollout's log-probabilities and values are
computed afresh under them, so that the first ratio of every update is exactly 1.

With ``policy_average`` > 0 the network that acts and learns is :attr:`PPO.actor`, a copy of
the policy, and :attr:`PPO.policy` (what is evaluated and saved) is its Polyak average, moved
``1 - policy_average`` of the way to the actor after each update.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch

from plaid.algos import losses
from plaid.algos.base import Algorithm, check_finite, move_average, update_precision
from plaid.algos.config import LR_SCHEDULES, PPOConfig

__all__ = ["LR_SCHEDULES", "PPO", "PPOConfig"]


class PPO(Algorithm):
    name = "ppo"

    def __init__(self, policy, value, config: PPOConfig, num_envs: int):
        self.policy, self.value, self.config = policy, value, config
        self.num_envs = num_envs
        self.lr = config.lr
        # the network that acts and learns: the policy itself, or a copy the policy averages
        self.actor = copy.deepcopy(policy) if config.policy_average > 0 else policy
        params = [p for p in self.actor.parameters() if p.requires_grad]
        self.optimizer = torch.optim.Adam(
            [{"params": params}, {"params": list(value.parameters())}], lr=config.lr
        )
        self.zero_counters()
        t, n = config.num_steps, num_envs
        self._obs: np.ndarray | None = None  # (T + 1, N, obs) allocated on first act
        self._actions: np.ndarray | None = None
        self._rewards = np.zeros((t, n), dtype=np.float32)
        self._terminated = np.zeros((t, n), dtype=bool)
        self._ended = np.zeros((t, n), dtype=bool)
        self._final: list[tuple[int, np.ndarray, np.ndarray]] = []  # (t, env ids, last obs)
        self._t = 0

    # --- gathering -----------------------------------------------------------------------------

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._obs is None:
            t, n = self.config.num_steps, self.num_envs
            self._obs = np.zeros((t + 1, n, obs.shape[1]), dtype=np.float32)
        self._obs[self._t] = obs
        mean = self.actor(torch.from_numpy(self._obs[self._t]))
        actions = (mean + self.actor.std * torch.randn_like(mean)).numpy()
        if self._actions is None:
            self._actions = np.zeros((self.config.num_steps,) + actions.shape, dtype=np.float32)
        self._actions[self._t] = actions
        return actions

    def process_env_step(self, next_obs, rewards, terminated, truncated, infos) -> None:
        t = self._t
        self._rewards[t] = rewards
        self._terminated[t] = terminated
        self._ended[t] = terminated | truncated
        cut = truncated & ~terminated
        if cut.any():
            ids = np.flatnonzero(cut)
            self._final.append((t, ids, np.asarray(infos["final_obs"])[ids].astype(np.float32)))
        self._t += 1
        if self._t == self.config.num_steps:
            self._obs[self._t] = next_obs

    def ready(self) -> bool:
        return self._t == self.config.num_steps

    # --- learning ------------------------------------------------------------------------------

    def update(self) -> dict[str, float]:
        cfg = self.config
        t, n = cfg.num_steps, self.num_envs
        obs_all = torch.from_numpy(self._obs)  # (T + 1, N, D)
        flat_obs = obs_all[:t].reshape(t * n, -1)
        self.feed_normalizers(flat_obs)
        actions = torch.from_numpy(self._actions).reshape(t * n, -1)
        with torch.no_grad():
            values_all = self.value(obs_all.reshape((t + 1) * n, -1)).reshape(t + 1, n)
            next_values = values_all[1:].clone()
            for step, ids, final_obs in self._final:
                next_values[step, torch.from_numpy(ids)] = self.value(torch.from_numpy(final_obs))
            with self._precision():  # as the epochs compute it: the first ratio is exactly 1
                old_log_prob = self.actor.log_prob(flat_obs, actions)
            adv, returns = losses.gae(
                torch.from_numpy(self._rewards), values_all[:t], next_values,
                torch.from_numpy(self._terminated), torch.from_numpy(self._ended),
                cfg.gamma, cfg.lam,
            )
        old_values = values_all[:t].reshape(-1)
        adv, returns = adv.reshape(-1), returns.reshape(-1)

        stats: dict[str, list[float]] = {k: [] for k in (
            "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction")}
        size = t * n
        mb = min(cfg.minibatch_size, size)
        stopped_early = False
        for _ in range(cfg.epochs):
            perm = torch.randperm(size)
            for start in range(0, size - mb + 1, mb):
                idx = perm[start:start + mb]
                with self._precision():
                    dist = self.actor.distribution(flat_obs[idx])
                    log_prob = dist.log_prob(actions[idx]).sum(-1)
                    new_values = self.value(flat_obs[idx])
                a = adv[idx]
                if cfg.normalize_advantages:
                    a = (a - a.mean()) / (a.std() + 1e-8)
                pl, ps = losses.ppo_policy_loss(log_prob, old_log_prob[idx], a, cfg.clip)
                vl = losses.value_loss(new_values.float(), returns[idx], old_values[idx],
                                       cfg.value_clip or None)
                entropy = dist.entropy().sum(-1).mean()
                loss = pl + vl - cfg.entropy_coef * entropy
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                for module in (self.actor, self.value):
                    torch.nn.utils.clip_grad_norm_(module.parameters(), cfg.max_grad_norm)
                self.optimizer.step()
                kl = float(ps["approx_kl"])
                for k, v in (("policy_loss", pl), ("value_loss", vl), ("entropy", entropy),
                             ("approx_kl", kl), ("clip_fraction", ps["clip_fraction"])):
                    stats[k].append(float(v.detach()) if torch.is_tensor(v) else v)
                if cfg.lr_schedule == "adaptive":
                    if kl > 2.0 * cfg.desired_kl:
                        self.lr = max(1e-5, self.lr / 1.5)
                    elif kl < 0.5 * cfg.desired_kl:
                        self.lr = min(1e-2, self.lr * 1.5)
                    for group in self.optimizer.param_groups:
                        group["lr"] = self.lr
                if cfg.max_kl and kl > cfg.max_kl:
                    stopped_early = True
                    break
            if stopped_early:
                break

        if self.actor is not self.policy:
            self.average_policy()
        self.updates += 1
        self._t = 0
        self._final = []
        out = {k: float(np.mean(v)) for k, v in stats.items() if v}
        out.update(
            explained_variance=losses.explained_variance(old_values, returns),
            lr=self.lr,
            std=float(self.actor.std.detach().mean()),
            stopped_early=float(stopped_early),
            updates=float(self.updates),
        )
        check_finite(out, [k for k in out if k != "explained_variance"], "PPO")
        return out

    def average_policy(self) -> None:
        """The policy's weights (its std too) move ``1 - policy_average`` of the way to the
        actor's."""
        move_average(self.policy.parameters(), self.actor.parameters(), self.config.policy_average)

    def _precision(self) -> torch.autocast:
        """The update's autocast: bfloat16 products when ``update_dtype`` is bfloat16."""
        return update_precision(self.config.update_dtype)

    # --- persistence ---------------------------------------------------------------------------

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"optimizer": self.optimizer}

    def extra_state(self) -> dict[str, Any]:
        state: dict[str, Any] = {"lr": self.lr}
        if self.actor is not self.policy:
            state["actor"] = self.actor.state_dict()
        return state

    def load_extra_state(self, state) -> None:
        self.lr = float(state["lr"])
        if self.actor is not self.policy:
            if "actor" not in state:
                raise KeyError("this PPO state has no trained actor: it was saved with "
                               "ppo.policy_average 0, and cannot resume with it > 0")
            self.actor.load_state_dict(state["actor"])
        self._t = 0
        self._final = []
