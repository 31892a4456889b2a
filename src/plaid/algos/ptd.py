"""The paper's learner: an actor-critic with the Positive Temporal Difference update (CACLA).

PLAiD (Berseth et al. 2018, section 3.1 and appendix 8.2) trains with CACLA (van Hasselt and
Wiering 2007): the critic ``V`` learns by TD(0) regression, and the actor's mean is pulled towards
an *explored* action only where that action's TD error is positive,

    delta = r + gamma * (1 - terminated) * V(s') - V(s)
    critic:  minimise 0.5 * (V(s) - [r + gamma * (1 - terminated) * V(s')])^2
    actor:   minimise 0.5 * ||mu(s) - a||^2  over samples with explored and delta > 0

Choices made here, each a field of :class:`PTDConfig`:

* **Exploration** is epsilon-greedy (appendix 8.2): each env, each step, with probability
  ``epsilon`` takes ``mu(s) + N(0, noise_std^2)`` (``noise_std`` 0.2 is 0.1 of the [-1, 1] action
  range), otherwise ``mu(s)`` exactly. Every action is clipped to the env's [-1, 1] box, so the
  stored action is the one the env executed. ``epsilon`` anneals linearly from
  ``epsilon_start`` to ``epsilon_end`` over ``epsilon_anneal_steps`` **gradient steps** (minibatch
  updates): the paper's "iterations" are training updates (8.2.1 counts its other anneal in
  "training updates"). The policy's ``log_std`` is neither used nor trained by PTD (it stays as
  built); the exploration std is ``noise_std``.
* **Replay**: a ring buffer of ``replay_size`` transitions (obs, action, reward, next_obs,
  terminated, explored). For a step that ended an episode, ``next_obs`` is ``info["final_obs"]``
  (same-step autoreset), so truncated steps bootstrap from the episode's last state; terminated
  steps never bootstrap.
* **Targets**: computed with the current critic under ``no_grad`` (semi-gradient TD(0), no target
  network). The TD error of each sampled minibatch is computed once, before the critic's step,
  and serves both as the critic's target and as the actor's mask.
* **Schedule**: :meth:`ready` is true every ``steps_per_update`` env steps per env once the buffer
  holds ``warmup_steps`` transitions; :meth:`update` then runs ``grad_steps_per_update``
  minibatch gradient steps (defaults: 16 and 16, one gradient step of 32 samples per step of the
  vector env, a replay ratio of 0.5 with 64 envs).
* **Normalisers**: at each update, both networks' observation normalisers take in the
  observations gathered since the previous update (the same data for both), before the gradient
  steps; the replay holds raw observations, so every minibatch is normalised with the statistics
  the networks are being trained under.
* **Averaged actor** (``actor_average`` > 0, 0.999 by default): CACLA trains a copy of the
  policy, and the policy that acts, is evaluated and is saved is an exponential (Polyak) average
  of the copy's weights, updated after every gradient step. The update rule is the paper's; what
  acts is the average of the recent actors rather than the latest one.
* **Optimisers**: one per network, SGD with momentum (the paper) or Adam (the released code). An
  actor step is skipped when no sample of the minibatch qualifies (explored with delta > 0), so
  momentum alone never moves the actor.

Defaults: the released code's batch (32), replay (20,000), gamma (0.95) and critic rate (1e-3),
the paper's optimiser (SGD, momentum 0.9) and exploration. This implementation's: the actor
rate (1e-3), a gradient clip (1.0) and the averaged actor (0.999). 2-minute runs on flat (64
envs, 512 x 256 nets, seed 0, 20 s evaluations) reached a score of 0.04 (actor rate 1e-4: no
learning), 0.27-0.43 (1e-3) and 0.75 with no falls (3e-3), but over 7-15 minutes only the
averaged actor at 1e-3 kept walking (docs/DECISIONS.md, "Positive-TD that keeps walking").

Training episodes: the released code caps them at 256 actions; that is the env's business
(``env.episode_seconds``: 256 actions at 30 Hz are 8.53 s), not the learner's.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch

from plaid.algos import losses
from plaid.algos.base import BufferedAlgorithm, check_finite, move_average
from plaid.algos.buffers import RingBuffer, new_rng
from plaid.algos.config import OPTIMIZERS, PTDConfig
from plaid.runtime import torch_threads

__all__ = ["ACTION_LIMIT", "OPTIMIZERS", "PTD", "PTDConfig", "ReplayBuffer"]

ACTION_LIMIT = 1.0  # the env's action box is [-1, 1] in every dimension


class ReplayBuffer(RingBuffer):
    """The replay: transitions (obs, action, reward, next obs, terminated, explored)."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int):
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        super().__init__(capacity, {
            "obs": ((obs_dim,), np.float32), "actions": ((action_dim,), np.float32),
            "rewards": ((), np.float32), "next_obs": ((obs_dim,), np.float32),
            "terminated": ((), bool), "explored": ((), bool),
        }, name="replay")


class PTD(BufferedAlgorithm):
    """Positive-TD actor-critic (CACLA) with epsilon-greedy Gaussian exploration and replay."""

    name = "ptd"
    store_key = "replay"

    def __init__(self, policy, value, config: PTDConfig, num_envs: int):
        self.policy, self.value, self.config = policy, value, config
        self.num_envs = int(num_envs)
        # the network CACLA trains: the policy itself, or a copy that the policy averages
        self.actor = copy.deepcopy(policy) if config.actor_average > 0 else policy
        self.actor_params = self.actor.mean_parameters()
        self._averaged = policy.mean_parameters()
        self.actor_optimizer = self._optimizer(self.actor_params, config.actor_lr)
        self.critic_optimizer = self._optimizer(list(value.parameters()), config.critic_lr)
        self.obs_dim = max(policy.obs_dim, value.obs_dim)
        self.action_dim = policy.action_dim
        self.buffer = ReplayBuffer(config.replay_size, self.obs_dim, self.action_dim)
        self.rng = new_rng()
        self.zero_counters()
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _optimizer(self, params, lr: float) -> torch.optim.Optimizer:
        if self.config.optimizer == "sgd":
            return torch.optim.SGD(params, lr=lr, momentum=self.config.momentum)
        return torch.optim.Adam(params, lr=lr)

    @property
    def store(self) -> ReplayBuffer:
        return self.buffer

    @property
    def epsilon(self) -> float:
        return self.config.epsilon(self.grad_steps)

    # --- gathering -----------------------------------------------------------------------------

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        mean = self.policy(torch.from_numpy(obs)).numpy()
        n = mean.shape[0]
        explored = self.rng.random(n) < self.epsilon
        noise = self.rng.standard_normal(mean.shape).astype(np.float32) * self.config.noise_std
        actions = np.where(explored[:, None], mean + noise, mean)
        actions = np.clip(actions, -ACTION_LIMIT, ACTION_LIMIT).astype(np.float32)
        self._pending = (obs[:, :self.obs_dim].copy(), actions, explored)
        return actions.copy()

    def process_env_step(self, next_obs, rewards, terminated, truncated, infos) -> None:
        if self._pending is None:
            raise RuntimeError("process_env_step without a preceding act")
        obs, actions, explored = self._pending
        self._pending = None
        terminated = np.asarray(terminated, dtype=bool)
        ended = terminated | np.asarray(truncated, dtype=bool)
        nxt = np.array(np.asarray(next_obs)[:, :self.obs_dim], dtype=np.float32)
        if ended.any():
            # same-step autoreset: next_obs of an ended env starts its next episode; the last
            # state of the one that ended is in final_obs
            rows = np.flatnonzero(ended)
            nxt[rows] = np.asarray(infos["final_obs"])[rows, :self.obs_dim]
            nxt[rows] = np.nan_to_num(nxt[rows], nan=0.0, posinf=0.0, neginf=0.0)
        self.buffer.add(obs=obs, actions=actions, rewards=np.asarray(rewards, dtype=np.float32),
                        next_obs=nxt, terminated=terminated, explored=explored)
        self.count_env_step(len(rewards))

    def ready(self) -> bool:
        cfg = self.config
        return (self.steps_since_update >= cfg.steps_per_update
                and len(self.buffer) >= max(cfg.warmup_steps, cfg.batch_size))

    # --- learning ------------------------------------------------------------------------------

    @torch.no_grad()
    def td_targets(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """``r + gamma * V(s')`` with the current critic, ``r`` where the step terminated (the
        value of a terminal step's next observation is never computed into the target, so not
        even a non-finite one can leak in)."""
        terminated = batch["terminated"]
        next_v = self.value(batch["next_obs"])
        next_v = torch.where(terminated, torch.zeros_like(next_v), next_v)
        return losses.td0_targets(batch["rewards"], next_v, terminated, self.config.gamma)

    def gradient_step(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        """One critic and one actor step on ``batch`` (the replay's fields as tensors)."""
        cfg = self.config
        obs, actions = batch["obs"], batch["actions"]
        targets = self.td_targets(batch)
        v = self.value(obs)
        critic_loss, td = losses.ptd_critic_loss(v, targets)
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        if cfg.max_grad_norm:
            torch.nn.utils.clip_grad_norm_(self.value.parameters(), cfg.max_grad_norm)
        self.critic_optimizer.step()

        explored = batch["explored"]
        mask = explored & (td > 0)
        actor_loss = losses.ptd_actor_loss(self.actor(obs), actions, td, explored)
        if mask.any():
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            if cfg.max_grad_norm:
                torch.nn.utils.clip_grad_norm_(self.actor_params, cfg.max_grad_norm)
            self.actor_optimizer.step()
        if self.actor is not self.policy:
            self.average_actor()
        self.grad_steps += 1
        n_explored = int(explored.sum())
        return {
            "actor_loss": float(actor_loss.detach()),
            "critic_loss": float(critic_loss.detach()),
            "td_error": float(td.mean()),
            "td_error_abs": float(td.abs().mean()),
            "value": float(v.detach().mean()),
            "explored": float(n_explored),
            "positive_td": float(mask.sum()),
            "actor_steps": float(bool(mask.any())),
        }

    def average_actor(self) -> None:
        """The acting policy's weights move ``1 - actor_average`` of the way to the actor's."""
        move_average(self._averaged, self.actor_params, self.config.actor_average)

    def update(self) -> dict[str, float]:
        with torch_threads(self.config.update_threads or None):
            return self._update()

    def _update(self) -> dict[str, float]:
        cfg = self.config
        self.update_normalizers()
        rows: dict[str, list[float]] = {}
        for _ in range(cfg.grad_steps_per_update):
            idx = self.rng.integers(0, len(self.buffer), cfg.batch_size)
            for k, v in self.gradient_step(self.buffer.batch(idx)).items():
                rows.setdefault(k, []).append(v)
        self.count_update()
        out = {k: float(np.mean(rows[k])) for k in
               ("actor_loss", "critic_loss", "td_error", "td_error_abs", "value")}
        explored, positive = float(np.sum(rows["explored"])), float(np.sum(rows["positive_td"]))
        out.update(
            explored_fraction=explored / (cfg.batch_size * cfg.grad_steps_per_update),
            positive_td_fraction=positive / explored if explored else float("nan"),
            actor_steps=float(np.sum(rows["actor_steps"])),
        )
        out.update(epsilon=self.epsilon, updates=float(self.updates),
                   grad_steps=float(self.grad_steps), replay_size=float(len(self.buffer)))
        check_finite(out, ("actor_loss", "critic_loss", "td_error"), "PTD")
        return out

    # --- persistence ---------------------------------------------------------------------------

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"actor_optimizer": self.actor_optimizer, "critic_optimizer": self.critic_optimizer}

    def extra_state(self) -> dict[str, Any]:
        state = super().extra_state()
        if self.actor is not self.policy:
            state["actor"] = self.actor.state_dict()
        return state

    def load_extra_state(self, state) -> None:
        super().load_extra_state(state)
        if self.actor is not self.policy:
            if "actor" not in state:
                raise KeyError("this PTD state has no averaged actor: it was saved with "
                               "ptd.actor_average 0, and cannot resume with it > 0")
            self.actor.load_state_dict(state["actor"])
        self._pending = None
