"""Policy distillation with DAgger (PLAiD section 4.1 and appendix 8.2.1).

A *student* policy and critic learn to reproduce frozen *experts*, one per task (terrain). Every
env belongs to one task (``env_tasks[i]``), and every state visited in env ``i`` is labelled with
the mean action and the value of *that task's* expert: the caller decides which expert serves
which task (in PLAiD, ``pi_i`` for tasks ``0..i`` and ``pi_(i+1)`` for the new one).

* **Collection** (:meth:`Distill.act`): each env, each step, with probability ``beta`` acts with
  its expert's mean action, otherwise with the student's mean plus ``N(0, noise^2)`` exploration
  noise. ``beta`` anneals linearly from ``beta_start`` (1) to ``beta_end`` (0) over
  ``anneal_updates`` updates (the paper's 10,000 "training updates"), and ``noise`` from
  ``noise_start`` to ``noise_end`` alongside it. The schedules are functions of :attr:`updates`
  (the number of :meth:`update` calls), so one rollout uses one value of each. Actions are
  returned unclipped (the env clips them to its box).
* **Labels** are computed at act time, under ``no_grad``, by the expert of each env's task (the
  expert is evaluated on the states of its own envs only) and stored with the state: the expert's
  mean action and value. Experts are frozen, so labelling later would give the same numbers;
  labelling once saves recomputing them over the aggregate dataset at every update.
* **States** are the observations handed to ``act`` (the states someone acted in). The last
  state of an ended episode (``info["final_obs"]``, same-step autoreset) is acted in by no one
  and is not stored; rewards and episode ends play no part in distillation.
* **Dataset**: DAgger aggregates. A ring buffer of the ``dataset_size`` most recent states
  (raw observation, task id, expert mean, expert value); ``dataset_size = 0`` keeps only the
  latest rollout.
* **Update** (every ``num_steps`` env steps per env): the student's policy and value normalisers
  take in the observations gathered since the last update; then ``epochs`` passes, each over a
  random draw without replacement of as many stored states as were gathered since the last update
  (the whole rollout when the dataset holds only it), in minibatches of ``minibatch_size`` (a
  last, partial minibatch is dropped). Each minibatch's loss is

      policy loss + value_coef * mean((V_student(s) - V_expert(s))^2)

  with the policy loss either ``mean((mu_student - mu_expert)^2)`` (``loss="mse"``, the paper's)
  or the closed-form ``KL(expert || student)`` of the two diagonal Gaussians, summed over the
  action dimensions and averaged over the minibatch (``loss="kl"``, the paper's future work;
  it also trains the student's ``log_std`` when that is learnable). One Adam optimiser, the
  gradient norm clipped per network.
* **Experts** are frozen on construction: ``requires_grad_(False)`` and ``eval()``; nothing here
  updates their normalisers. They are not part of :meth:`Distill.state_dict`: pass them again.
* **Randomness** (who acts, the noise, the minibatches) comes from one numpy ``PCG64`` generator,
  seeded from torch's global RNG unless ``seed`` is given, and saved in the state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from plaid.algos.base import Algorithm
from plaid.algos.buffers import RingBuffer, rng_from_state, rng_state

LOSSES = ("mse", "kl")


@dataclass(frozen=True)
class DistillConfig:
    num_steps: int = 128
    """Env steps per env between updates."""
    epochs: int = 5
    """Passes per update, each over as many stored states as were gathered since the last."""
    minibatch_size: int = 512
    """States per gradient step."""
    lr: float = 3e-4
    """Adam learning rate (student policy and critic)."""
    beta_start: float = 1.0
    """Probability that an env acts with its expert, at the first update."""
    beta_end: float = 0.0
    """... and after the anneal."""
    anneal_updates: int = 10_000
    """Updates over which beta and the noise anneal linearly (the paper's 10,000; 0: at once)."""
    noise_start: float = 0.2
    """Std of the student's exploration noise (action units) at the start: 0.1 of the [-1, 1]
    range, the paper's exploration std."""
    noise_end: float = 0.0
    """... and after the anneal (annealed along with beta, as in appendix 8.2.1)."""
    loss: str = "mse"
    """Policy loss: "mse" between the means (the paper's) or "kl" (KL(expert || student))."""
    value_coef: float = 1.0
    """Weight of the critic's regression onto the experts' values."""
    dataset_size: int = 200_000
    """States the aggregate dataset holds (ring buffer of the newest); 0: the latest rollout."""
    max_grad_norm: float = 1.0
    """Gradient norm clip, per network (0: none)."""

    def __post_init__(self) -> None:
        for name in ("num_steps", "epochs", "minibatch_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"distill.{name} must be an integer >= 1, got {v!r}")
        for name in ("anneal_updates", "dataset_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"distill.{name} must be an integer >= 0, got {v!r}")
        for name in ("beta_start", "beta_end"):
            v = getattr(self, name)
            if not (_number(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"distill.{name} must be in [0, 1], got {v!r}")
        if not (_number(self.lr) and math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"distill.lr must be > 0, got {self.lr!r}")
        for name in ("noise_start", "noise_end", "value_coef", "max_grad_norm"):
            v = getattr(self, name)
            if not (_number(v) and math.isfinite(v) and v >= 0):
                raise ValueError(f"distill.{name} must be a finite number >= 0, got {v!r}")
        if self.loss not in LOSSES:
            raise ValueError(f"distill.loss {self.loss!r} is not one of {LOSSES}")

    def _anneal(self, start: float, end: float, updates: int) -> float:
        if self.anneal_updates == 0:
            return float(end)
        frac = min(max(updates, 0) / self.anneal_updates, 1.0)
        return float(start + (end - start) * frac)

    def beta(self, updates: int) -> float:
        """Probability of acting with the expert after ``updates`` updates."""
        return self._anneal(self.beta_start, self.beta_end, updates)

    def noise(self, updates: int) -> float:
        """Std of the student's exploration noise after ``updates`` updates."""
        return self._anneal(self.noise_start, self.noise_end, updates)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def gaussian_kl(mean_p: Tensor, log_std_p: Tensor, mean_q: Tensor, log_std_q: Tensor) -> Tensor:
    """``KL(N(mean_p, std_p^2) || N(mean_q, std_q^2))`` per dimension (broadcasting):

    ``log(std_q / std_p) + (std_p^2 + (mean_p - mean_q)^2) / (2 std_q^2) - 1/2``.
    Sum over the last dimension for a diagonal Gaussian.
    """
    var_p = torch.exp(2.0 * log_std_p)
    var_q = torch.exp(2.0 * log_std_q)
    return log_std_q - log_std_p + (var_p + (mean_p - mean_q) ** 2) / (2.0 * var_q) - 0.5


class DistillDataset(RingBuffer):
    """The aggregated dataset: states with their task and their expert's mean and value."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int):
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        super().__init__(capacity, {
            "obs": ((obs_dim,), np.float32), "task": ((), np.int64),
            "expert_mean": ((action_dim,), np.float32), "expert_value": ((), np.float32),
        }, name="distillation dataset")


class Distill(Algorithm):
    """DAgger distillation of per-task experts into one student policy and critic."""

    name = "distill"

    def __init__(self, student_policy, student_value,
                 experts: Mapping[str, tuple[torch.nn.Module, torch.nn.Module]],
                 env_tasks: Sequence[str], config: DistillConfig, num_envs: int,
                 seed: int | None = None):
        self.policy, self.value, self.config = student_policy, student_value, config
        self.num_envs = int(num_envs)
        env_tasks = [str(t) for t in env_tasks]
        if len(env_tasks) != self.num_envs:
            raise ValueError(f"env_tasks has {len(env_tasks)} entries for {self.num_envs} envs")
        if not experts:
            raise ValueError("distillation needs at least one expert")
        missing = sorted(set(env_tasks) - set(experts))
        if missing:
            raise ValueError(f"no expert for the task(s) {missing}; experts: {sorted(experts)}")
        self.tasks: tuple[str, ...] = tuple(experts)
        self.env_tasks = tuple(env_tasks)
        self.env_task_ids = np.array([self.tasks.index(t) for t in env_tasks], dtype=np.int64)
        student_params = {id(p) for m in (student_policy, student_value) for p in m.parameters()}
        self.experts: dict[str, tuple[torch.nn.Module, torch.nn.Module]] = {}
        for task, pair in experts.items():
            policy, value = pair
            for m in (policy, value):
                if any(id(p) in student_params for p in m.parameters()):
                    raise ValueError(f"the expert of {task!r} shares parameters with the "
                                     f"student; pass a copy (copy.deepcopy) as the student")
                m.requires_grad_(False)
                m.eval()
            if policy.action_dim != student_policy.action_dim:
                raise ValueError(f"the expert of {task!r} has {policy.action_dim} actions, the "
                                 f"student {student_policy.action_dim}")
            self.experts[task] = (policy, value)
        # the experts' state-independent log stds, one row per task (for the KL loss)
        self.expert_log_std = torch.stack(
            [self.experts[t][0].log_std.detach().clone() for t in self.tasks])

        self.obs_dim = max([student_policy.obs_dim, student_value.obs_dim]
                           + [m.obs_dim for pair in self.experts.values() for m in pair])
        self.action_dim = student_policy.action_dim
        capacity = config.dataset_size or config.num_steps * self.num_envs
        if capacity < config.num_steps * self.num_envs:
            raise ValueError(f"distill.dataset_size ({config.dataset_size}) must be 0 or at least "
                             f"num_steps * num_envs ({config.num_steps * self.num_envs})")
        self.dataset = DistillDataset(capacity, self.obs_dim, self.action_dim)

        self.policy_params = [p for p in student_policy.parameters() if p.requires_grad]
        self.value_params = [p for p in student_value.parameters() if p.requires_grad]
        self.optimizer = torch.optim.Adam(
            [{"params": self.policy_params}, {"params": self.value_params}], lr=config.lr)
        if seed is None:
            seed = int(torch.randint(0, 2**62, (1,), dtype=torch.int64).item())
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.updates = 0  # update() calls (the anneal's clock)
        self.grad_steps = 0
        self.env_steps = 0  # states gathered (all envs)
        self.steps_since_update = 0  # env steps per env since the last update
        self.new_since_update = 0  # states since the last update (normalisers, pass size)
        self.expert_actions = 0  # actions taken by experts since the last update
        self.last_expert_mask = np.zeros(self.num_envs, dtype=bool)  # who acted with its expert
        self._pending = False

    # --- the schedule --------------------------------------------------------------------------

    @property
    def beta(self) -> float:
        """Probability that an env acts with its expert in the current rollout."""
        return self.config.beta(self.updates)

    @property
    def noise(self) -> float:
        """Std of the student's exploration noise in the current rollout."""
        return self.config.noise(self.updates)

    # --- gathering -----------------------------------------------------------------------------

    @torch.no_grad()
    def expert_labels(self, obs: np.ndarray | Tensor,
                      task_ids: np.ndarray) -> tuple[Tensor, Tensor]:
        """Each row's own task expert's mean action ``(n, action_dim)`` and value ``(n,)``."""
        obs = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
        task_ids = np.asarray(task_ids)
        mean = torch.zeros(obs.shape[0], self.action_dim)
        value = torch.zeros(obs.shape[0])
        for k, task in enumerate(self.tasks):
            rows = np.flatnonzero(task_ids == k)
            if len(rows):
                policy, critic = self.experts[task]
                r = torch.from_numpy(rows)
                mean[r] = policy(obs[r])
                value[r] = critic(obs[r])
        return mean, value

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape[0] != self.num_envs:
            raise ValueError(f"act got {obs.shape[0]} observations for {self.num_envs} envs")
        obs_t = torch.from_numpy(obs)
        expert_mean, expert_value = self.expert_labels(obs_t, self.env_task_ids)
        student_mean = self.policy(obs_t)
        use_expert = self.rng.random(self.num_envs) < self.beta
        noise = self.rng.standard_normal((self.num_envs, self.action_dim)).astype(np.float32)
        student_action = student_mean.numpy() + self.noise * noise
        actions = np.where(use_expert[:, None], expert_mean.numpy(), student_action)
        self.dataset.add(obs=obs, task=self.env_task_ids, expert_mean=expert_mean.numpy(),
                         expert_value=expert_value.numpy())
        self.expert_actions += int(use_expert.sum())
        self.last_expert_mask = use_expert
        self._pending = True
        return actions.astype(np.float32)

    def process_env_step(self, next_obs, rewards, terminated, truncated, infos) -> None:
        # the labels need no rewards or next states: the visited state was stored by act, and
        # same-step autoreset hands the next episode's first state to the next act
        if not self._pending:
            raise RuntimeError("process_env_step without a preceding act")
        self._pending = False
        self.env_steps += self.num_envs
        self.new_since_update += self.num_envs
        self.steps_since_update += 1

    def ready(self) -> bool:
        return self.steps_since_update >= self.config.num_steps

    # --- learning ------------------------------------------------------------------------------

    def update_normalizers(self) -> None:
        """The student's normalisers take in the states gathered since the last update."""
        rows = self.dataset.newest(self.new_since_update)
        if len(rows):
            obs = torch.from_numpy(self.dataset.obs[rows])
            self.policy.update_normalizer(obs)
            self.value.update_normalizer(obs)

    def losses(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """The student's losses on ``batch`` (the dataset's fields as tensors)."""
        obs, target = batch["obs"], batch["expert_mean"]
        mean = self.policy(obs)
        sq = (mean - target) ** 2
        action_mse = sq.mean()
        kl = gaussian_kl(target, self.expert_log_std[batch["task"]], mean,
                         self.policy.log_std.expand_as(mean)).sum(-1).mean()
        value_mse = ((self.value(obs) - batch["expert_value"]) ** 2).mean()
        policy_loss = action_mse if self.config.loss == "mse" else kl
        return {"loss": policy_loss + self.config.value_coef * value_mse,
                "action_mse": action_mse, "value_mse": value_mse, "kl": kl,
                "sq_per_sample": sq.detach().mean(-1)}

    def update(self) -> dict[str, float]:
        cfg = self.config
        self.update_normalizers()
        size, per_pass = len(self.dataset), min(self.new_since_update, len(self.dataset))
        if per_pass == 0:
            per_pass = size
        mb = min(cfg.minibatch_size, per_pass)
        rows: dict[str, list[float]] = {"loss": [], "action_mse": [], "value_mse": [], "kl": []}
        task_sq = np.zeros(len(self.tasks))
        task_n = np.zeros(len(self.tasks))
        for _ in range(cfg.epochs if mb else 0):
            perm = self.rng.permutation(size)[:per_pass]
            for start in range(0, per_pass - mb + 1, mb):
                batch = self.dataset.batch(perm[start:start + mb])
                out = self.losses(batch)
                self.optimizer.zero_grad(set_to_none=True)
                out["loss"].backward()
                if cfg.max_grad_norm:
                    for params in (self.policy_params, self.value_params):
                        torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                self.optimizer.step()
                self.grad_steps += 1
                for k in rows:
                    rows[k].append(float(out[k].detach()))
                task = batch["task"].numpy()
                np.add.at(task_sq, task, out["sq_per_sample"].numpy().astype(np.float64))
                np.add.at(task_n, task, 1.0)

        gathered = self.new_since_update
        stats = {k: float(np.mean(v)) if v else float("nan") for k, v in rows.items()}
        for k, task in enumerate(self.tasks):
            if task_n[k]:
                stats[f"action_mse_{task}"] = float(task_sq[k] / task_n[k])
        stats.update(
            beta=self.beta,  # the values the rollout just learned from was gathered under
            noise=self.noise,
            expert_fraction=self.expert_actions / gathered if gathered else float("nan"),
        )
        self.updates += 1
        self.steps_since_update = 0
        self.new_since_update = 0
        self.expert_actions = 0
        if not cfg.dataset_size:
            self.dataset.clear()
        stats.update(updates=float(self.updates), grad_steps=float(self.grad_steps),
                     dataset_size=float(size), env_steps=float(self.env_steps))
        bad = {k: v for k, v in stats.items() if k in ("loss", "action_mse", "value_mse")
               and rows[k] and not math.isfinite(v)}
        if bad:
            raise FloatingPointError(f"distillation update produced non-finite values: {stats}")
        return stats

    # --- persistence ---------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy.state_dict(),
            "value": self.value.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "tasks": list(self.tasks),
            "env_tasks": list(self.env_tasks),
            "updates": self.updates,
            "grad_steps": self.grad_steps,
            "env_steps": self.env_steps,
            "steps_since_update": self.steps_since_update,
            "new_since_update": self.new_since_update,
            "expert_actions": self.expert_actions,
            "beta": self.beta,
            "noise": self.noise,
            "rng": rng_state(self.rng),
            "dataset": self.dataset.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if list(state["tasks"]) != list(self.tasks) or list(state["env_tasks"]) != list(
                self.env_tasks):
            raise ValueError(f"distillation state is for tasks {list(state['tasks'])} on envs "
                             f"{list(state['env_tasks'])}; this learner has {list(self.tasks)} "
                             f"on {list(self.env_tasks)}")
        self.policy.load_state_dict(state["policy"])
        self.value.load_state_dict(state["value"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.updates = int(state["updates"])
        self.grad_steps = int(state["grad_steps"])
        self.env_steps = int(state["env_steps"])
        self.steps_since_update = int(state["steps_since_update"])
        self.new_since_update = int(state["new_since_update"])
        self.expert_actions = int(state["expert_actions"])
        self.rng = rng_from_state(state["rng"])
        self.dataset.load_state_dict(state["dataset"])
        self._pending = False
