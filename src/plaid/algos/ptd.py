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
* **Optimisers**: one per network, SGD with momentum (the paper) or Adam (the released code). An
  actor step is skipped when no sample of the minibatch qualifies (explored with delta > 0), so
  momentum alone never moves the actor.

Defaults: the released code's batch (32), replay (20,000), gamma (0.95) and critic rate (1e-3),
the paper's optimiser (SGD, momentum 0.9) and exploration. The actor rate is this
implementation's: 2-minute runs on flat (64 envs, 512 x 256 nets, seed 0, 20 s evaluations)
reached a score of 0.04 (1e-4: no learning), 0.27-0.43 (1e-3) and 0.75 with no falls (3e-3).

Training episodes: the released code caps them at 256 actions; that is the env's business
(``env.episode_seconds``: 256 actions at 30 Hz are 8.53 s), not the learner's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from plaid.algos import losses
from plaid.algos.base import Algorithm
from plaid.algos.buffers import RingBuffer, rng_from_state, rng_state

OPTIMIZERS = ("sgd", "adam")
ACTION_LIMIT = 1.0  # the env's action box is [-1, 1] in every dimension


@dataclass(frozen=True)
class PTDConfig:
    optimizer: str = "sgd"
    """sgd (with momentum, the paper's) or adam (the released code's)."""
    momentum: float = 0.9
    """SGD momentum (ignored by adam)."""
    actor_lr: float = 3e-3
    """Learning rate of the policy. With SGD (momentum 0.9) the released code's 1e-4 (an Adam
    rate) barely moved the policy in 2 minutes on flat; 1e-3 and 3e-3 both learned, 3e-3 faster
    (one seed each, see the module docstring)."""
    critic_lr: float = 1e-3
    """Learning rate of the value function (the released code's; stable under SGD here)."""
    batch_size: int = 32
    """Transitions per gradient step (the released code's)."""
    replay_size: int = 20_000
    """Transitions the replay buffer holds (the released code's)."""
    gamma: float = 0.95
    """Discount (the paper's)."""
    epsilon_start: float = 0.2
    """Probability of an exploratory action at the start."""
    epsilon_end: float = 0.1
    """... and after the anneal."""
    epsilon_anneal_steps: int = 100_000
    """Gradient steps (minibatch updates) over which epsilon anneals linearly (0: at once)."""
    noise_std: float = 0.2
    """Std of the exploration noise in action units (0.1 of the [-1, 1] range)."""
    steps_per_update: int = 16
    """Env steps per env between updates."""
    grad_steps_per_update: int = 16
    """Minibatch gradient steps per update."""
    warmup_steps: int = 2048
    """Transitions (all envs together) in the buffer before the first update."""
    max_grad_norm: float = 0.0
    """Gradient norm clip, per network (0: none)."""
    update_threads: int = 1
    """PyTorch threads for the gradient steps (0: whatever the caller set). Minibatches of 32
    gain nothing from a second thread, and on a busy 2-core machine it made them 30x slower."""

    def __post_init__(self) -> None:
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"ptd.optimizer {self.optimizer!r} is not one of {OPTIMIZERS}")
        for name in ("batch_size", "replay_size", "steps_per_update", "grad_steps_per_update"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"ptd.{name} must be an integer >= 1, got {v!r}")
        for name in ("epsilon_anneal_steps", "warmup_steps", "update_threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"ptd.{name} must be an integer >= 0, got {v!r}")
        for name in ("gamma", "epsilon_start", "epsilon_end"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ValueError(f"ptd.{name} must be in [0, 1], got {v!r}")
        for name in ("actor_lr", "critic_lr", "noise_std"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"ptd.{name} must be > 0, got {v!r}")
        if not (isinstance(self.momentum, (int, float)) and 0.0 <= self.momentum < 1.0):
            raise ValueError(f"ptd.momentum must be in [0, 1), got {self.momentum!r}")
        if not (isinstance(self.max_grad_norm, (int, float)) and self.max_grad_norm >= 0):
            raise ValueError(f"ptd.max_grad_norm must be >= 0, got {self.max_grad_norm!r}")
        if self.batch_size > self.replay_size:
            raise ValueError(f"ptd.batch_size ({self.batch_size}) must be <= ptd.replay_size "
                             f"({self.replay_size})")

    def epsilon(self, grad_steps: int) -> float:
        """Exploration probability after ``grad_steps`` gradient steps."""
        if self.epsilon_anneal_steps == 0:
            return float(self.epsilon_end)
        frac = min(max(grad_steps, 0) / self.epsilon_anneal_steps, 1.0)
        return float(self.epsilon_start + (self.epsilon_end - self.epsilon_start) * frac)


class ReplayBuffer(RingBuffer):
    """The replay: transitions (obs, action, reward, next obs, terminated, explored)."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int):
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        super().__init__(capacity, {
            "obs": ((obs_dim,), np.float32), "actions": ((action_dim,), np.float32),
            "rewards": ((), np.float32), "next_obs": ((obs_dim,), np.float32),
            "terminated": ((), bool), "explored": ((), bool),
        }, name="replay")


class PTD(Algorithm):
    """Positive-TD actor-critic (CACLA) with epsilon-greedy Gaussian exploration and replay."""

    name = "ptd"

    def __init__(self, policy, value, config: PTDConfig, num_envs: int):
        self.policy, self.value, self.config = policy, value, config
        self.num_envs = int(num_envs)
        self.actor_params = [p for n, p in policy.named_parameters() if n != "log_std"]
        self.actor_optimizer = self._optimizer(self.actor_params, config.actor_lr)
        self.critic_optimizer = self._optimizer(list(value.parameters()), config.critic_lr)
        self.obs_dim = max(policy.obs_dim, value.obs_dim)
        self.action_dim = policy.action_dim
        self.buffer = ReplayBuffer(config.replay_size, self.obs_dim, self.action_dim)
        seed = int(torch.randint(0, 2**62, (1,), dtype=torch.int64).item())
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.updates = 0  # update() calls
        self.grad_steps = 0  # minibatch gradient steps
        self.env_steps = 0  # transitions gathered (all envs)
        self.steps_since_update = 0  # env steps per env since the last update
        self.new_since_update = 0  # transitions since the last update (for the normalisers)
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _optimizer(self, params, lr: float) -> torch.optim.Optimizer:
        if self.config.optimizer == "sgd":
            return torch.optim.SGD(params, lr=lr, momentum=self.config.momentum)
        return torch.optim.Adam(params, lr=lr)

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
        n = len(rewards)
        self.env_steps += n
        self.new_since_update += n
        self.steps_since_update += 1

    def ready(self) -> bool:
        cfg = self.config
        return (self.steps_since_update >= cfg.steps_per_update
                and len(self.buffer) >= max(cfg.warmup_steps, cfg.batch_size))

    # --- learning ------------------------------------------------------------------------------

    def update_normalizers(self) -> None:
        """Both normalisers take in the observations gathered since the last update."""
        rows = self.buffer.newest(self.new_since_update)
        if len(rows):
            obs = torch.from_numpy(self.buffer.obs[rows])
            self.policy.update_normalizer(obs)
            self.value.update_normalizer(obs)
        self.new_since_update = 0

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
        td = (targets - v).detach()
        critic_loss = 0.5 * ((v - targets) ** 2).mean()
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        if cfg.max_grad_norm:
            torch.nn.utils.clip_grad_norm_(self.value.parameters(), cfg.max_grad_norm)
        self.critic_optimizer.step()

        explored = batch["explored"]
        mask = explored & (td > 0)
        actor_loss = losses.ptd_actor_loss(self.policy(obs), actions, td, explored)
        if mask.any():
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            if cfg.max_grad_norm:
                torch.nn.utils.clip_grad_norm_(self.actor_params, cfg.max_grad_norm)
            self.actor_optimizer.step()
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

    def update(self) -> dict[str, float]:
        threads = torch.get_num_threads()
        if self.config.update_threads:
            torch.set_num_threads(self.config.update_threads)
        try:
            return self._update()
        finally:
            torch.set_num_threads(threads)

    def _update(self) -> dict[str, float]:
        cfg = self.config
        self.update_normalizers()
        rows: dict[str, list[float]] = {}
        for _ in range(cfg.grad_steps_per_update):
            idx = self.rng.integers(0, len(self.buffer), cfg.batch_size)
            for k, v in self.gradient_step(self.buffer.batch(idx)).items():
                rows.setdefault(k, []).append(v)
        self.updates += 1
        self.steps_since_update = 0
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
        bad = {k: v for k, v in out.items() if k in ("actor_loss", "critic_loss", "td_error")
               and not math.isfinite(v)}
        if bad:
            raise FloatingPointError(f"PTD update produced non-finite values: {out}")
        return out

    # --- persistence ---------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy.state_dict(),
            "value": self.value.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "updates": self.updates,
            "grad_steps": self.grad_steps,
            "env_steps": self.env_steps,
            "steps_since_update": self.steps_since_update,
            "new_since_update": self.new_since_update,
            "epsilon": self.epsilon,
            "rng": rng_state(self.rng),
            "replay": self.buffer.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.policy.load_state_dict(state["policy"])
        self.value.load_state_dict(state["value"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.updates = int(state["updates"])
        self.grad_steps = int(state["grad_steps"])
        self.env_steps = int(state["env_steps"])
        self.steps_since_update = int(state["steps_since_update"])
        self.new_since_update = int(state["new_since_update"])
        self.rng = rng_from_state(state["rng"])
        self.buffer.load_state_dict(state["replay"])
        self._pending = None
