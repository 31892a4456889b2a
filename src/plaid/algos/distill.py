"""Policy distillation with DAgger (PLAiD section 4.1 and appendix 8.2.1).

A *student* policy and critic learn to reproduce frozen *experts*, one per task (terrain). Every
env belongs to one task (``env_tasks[i]``), and every state visited in env ``i`` is labelled with
the mean action and the value of *that task's* expert: the caller decides which expert serves
which task (in PLAiD, ``pi_i`` for tasks ``0..i`` and ``pi_(i+1)`` for the new one), or, on a
routed env, of the expert of the terrain under the biped.

* **Collection** (:meth:`Distill.act`): each env, each step, with probability ``beta`` acts with
  its expert's mean action, otherwise with the student's mean plus ``N(0, noise^2)`` exploration
  noise. ``beta`` anneals linearly from ``beta_start`` (1) to ``beta_end`` (0) over
  ``anneal_updates`` updates (the paper's 10,000 "training updates"), and ``noise`` from
  ``noise_start`` to ``noise_end`` alongside it. The schedules are functions of :attr:`updates`
  (the number of :meth:`update` calls), so one rollout uses one value of each. Actions are
  returned unclipped (the env clips them to its box).
* **Labels** are the mean action and the value of the expert of each env's task, under
  ``no_grad``, stored with the state. They are computed once, at the start of the update that
  follows a rollout, for the rollout's states in one batch per expert (each expert on the states
  of its own envs only): experts are frozen, so this gives the numbers labelling at act time
  would, with one forward pass per expert and update instead of one per step, and never a
  recomputation over the aggregate dataset. At act time an expert runs only on the states of
  the envs that act with it.
* **States** are the observations handed to ``act`` (the states someone acted in). The last
  state of an ended episode (``info["final_obs"]``, same-step autoreset) is acted in by no one
  and is not stored; rewards and episode ends play no part in distillation.
* **Dataset**: DAgger aggregates. A ring buffer of the ``dataset_size`` most recent states
  (raw observation, task id, expert mean, expert value); ``dataset_size = 0`` keeps only the
  latest rollout.
* **Update** (every ``num_steps`` env steps per env): the rollout's states are labelled, the
  student's policy and value normalisers take in them; then ``epochs`` passes, each over a
  random draw without replacement of as many stored states as were gathered since the last update
  (the whole rollout when the dataset holds only it), in minibatches of ``minibatch_size`` (a
  last, partial minibatch is dropped). Each minibatch's loss is

      policy loss + value_coef * mean((V_student(s) - V_expert(s))^2)

  (``value_coef = 0``: the policy loss alone, and the critic is left as it started, weights
  and normaliser: no value labels, forward or backward passes. The policy learns the same
  numbers as with any ``value_coef``, since the critic is a network of its own with its own
  clip, and Adam treats every parameter apart.)

  with the policy loss either ``mean((mu_student - mu_expert)^2)`` (``loss="mse"``, the paper's)
  or the closed-form ``KL(expert || student)`` of the two diagonal Gaussians, summed over the
  action dimensions and averaged over the minibatch (``loss="kl"``, the paper's future work;
  it also trains the student's ``log_std`` when that is learnable). One Adam optimiser, the
  gradient norm clipped per network; the forward and backward passes in ``update_dtype``; the
  learning rate constant or, with ``lr_decay_updates``, falling linearly to 0.
* **Routed envs** (``routed``: tasks with no expert of their own, whose terrain is made of
  other tasks' pieces, ``mixed``): each state is labelled by, and acted on with, the expert of
  the piece under the biped when it was visited (:attr:`Distill.router`), so that the student
  learns where two skills meet (the incline's top with a gap ahead) from the expert of each.
* **Experts** are frozen on construction: ``requires_grad_(False)`` and ``eval()``; nothing here
  updates their normalisers. They are not part of :meth:`Distill.state_dict`: pass them again.
* **Randomness** (who acts, the noise, the minibatches) comes from one numpy ``PCG64`` generator,
  seeded from torch's global RNG unless ``seed`` is given, and saved in the state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import torch
from torch import Tensor

from plaid.algos.base import BufferedAlgorithm, check_finite, update_precision
from plaid.algos.buffers import RingBuffer, new_rng
from plaid.algos.config import LOSSES, DistillConfig
from plaid.algos.losses import distill_loss, gaussian_kl

__all__ = ["LOSSES", "Distill", "DistillConfig", "DistillDataset", "gaussian_kl"]


class DistillDataset(RingBuffer):
    """The aggregated dataset: states with their task and their expert's mean and value."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int):
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        super().__init__(capacity, {
            "obs": ((obs_dim,), np.float32), "task": ((), np.int64),
            "expert_mean": ((action_dim,), np.float32), "expert_value": ((), np.float32),
        }, name="distillation dataset")


class Distill(BufferedAlgorithm):
    """DAgger distillation of per-task experts into one student policy and critic."""

    name = "distill"
    counters = BufferedAlgorithm.counters + ("expert_actions",)  # by experts since the update
    store_key = "dataset"

    def __init__(self, student_policy, student_value,
                 experts: Mapping[str, tuple[torch.nn.Module, torch.nn.Module]],
                 env_tasks: Sequence[str], config: DistillConfig, num_envs: int,
                 seed: int | None = None, routed: Sequence[str] = ()):
        self.policy, self.value, self.config = student_policy, student_value, config
        self.num_envs = int(num_envs)
        env_tasks = [str(t) for t in env_tasks]
        if len(env_tasks) != self.num_envs:
            raise ValueError(f"env_tasks has {len(env_tasks)} entries for {self.num_envs} envs")
        if not experts:
            raise ValueError("distillation needs at least one expert")
        routed = tuple(str(t) for t in routed)
        if set(routed) & set(experts):
            raise ValueError(f"routed tasks {sorted(set(routed) & set(experts))} are labelled by "
                             f"the experts of their pieces; they have no expert of their own")
        missing = sorted(set(env_tasks) - set(experts) - set(routed))
        if missing:
            raise ValueError(f"no expert for the task(s) {missing}; experts: {sorted(experts)}")
        self.tasks: tuple[str, ...] = tuple(experts)
        self.env_tasks = tuple(env_tasks)
        self.routed_envs = np.array([t in routed for t in env_tasks])
        """Envs whose states are labelled by the expert of the terrain under the biped."""
        self.env_task_ids = np.array([-1 if r else self.tasks.index(t)
                                      for t, r in zip(env_tasks, self.routed_envs)],
                                     dtype=np.int64)
        self.router: Callable[[], Sequence[str]] | None = None
        """Routed envs: a callable giving the terrain under each env's biped now (the env's
        ``terrains_under_roots``); set by whoever steps the env."""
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
        self.rng = new_rng(seed)
        self.zero_counters()  # updates is the anneal's clock; new_since_update the pass size
        self.last_expert_mask = np.zeros(self.num_envs, dtype=bool)  # who acted with its expert
        self._pending = False

    @property
    def store(self) -> DistillDataset:
        return self.dataset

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
    def expert_labels(self, obs: np.ndarray | Tensor, task_ids: np.ndarray,
                      values: bool = True) -> tuple[Tensor, Tensor | None]:
        """Each row's own task expert's mean action ``(n, action_dim)`` and value ``(n,)``
        (``None`` without ``values``: acting needs only the actions)."""
        obs = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
        task_ids = np.asarray(task_ids)
        mean = torch.zeros(obs.shape[0], self.action_dim)
        value = torch.zeros(obs.shape[0]) if values else None
        for k, task in enumerate(self.tasks):
            rows = np.flatnonzero(task_ids == k)
            if len(rows):
                policy, critic = self.experts[task]
                r = torch.from_numpy(rows)
                mean[r] = policy(obs[r])
                if value is not None:
                    value[r] = critic(obs[r])
        return mean, value

    def step_task_ids(self) -> np.ndarray:
        """The expert of each env's state now: its task's, or on a routed env the expert of
        the terrain under its biped (:attr:`router`)."""
        if not self.routed_envs.any():
            return self.env_task_ids
        if self.router is None:
            raise RuntimeError("routed envs need a router (the env's terrains_under_roots) "
                               "before act")
        under = self.router()
        ids = self.env_task_ids.copy()
        for i in np.flatnonzero(self.routed_envs):
            if under[i] not in self.experts:
                raise ValueError(f"env {i} is on {under[i]!r}, which no expert knows; the "
                                 f"experts: {', '.join(self.tasks)}")
            ids[i] = self.tasks.index(under[i])
        return ids

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape[0] != self.num_envs:
            raise ValueError(f"act got {obs.shape[0]} observations for {self.num_envs} envs")
        obs_t = torch.from_numpy(obs)
        student_mean = self.policy(obs_t)
        task_ids = self.step_task_ids()
        use_expert = self.rng.random(self.num_envs) < self.beta
        noise = self.rng.standard_normal((self.num_envs, self.action_dim)).astype(np.float32)
        actions = student_mean.numpy() + self.noise * noise
        if use_expert.any():
            ids = np.flatnonzero(use_expert)
            actions[ids] = self.expert_labels(obs_t[torch.from_numpy(ids)],
                                              task_ids[ids], values=False)[0].numpy()
        # labelled at the update (label_gathered): the experts are frozen
        self.dataset.add(obs=obs, task=task_ids,
                         expert_mean=np.zeros((self.num_envs, self.action_dim), np.float32),
                         expert_value=np.zeros(self.num_envs, np.float32))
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
        self.count_env_step(self.num_envs)

    def ready(self) -> bool:
        return self.steps_since_update >= self.config.num_steps

    # --- learning ------------------------------------------------------------------------------

    @property
    def distills_critic(self) -> bool:
        """Whether the critic learns the experts' values (``value_coef > 0``)."""
        return self.config.value_coef > 0

    def losses(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """The student's losses on ``batch`` (the dataset's fields as tensors)."""
        obs = batch["obs"]
        mean = self.policy(obs).float()  # float32 under a bfloat16 autocast too
        value = self.value(obs).float() if self.distills_critic else None
        return distill_loss(mean, self.policy.log_std.expand_as(mean), value,
                            batch["expert_mean"], self.expert_log_std[batch["task"]],
                            batch["expert_value"], self.config.loss, self.config.value_coef)

    def label_gathered(self) -> None:
        """Give the states gathered since the last update their experts' labels: each expert's
        mean action and value (the value only where the critic is distilled) on the states of
        its own envs, one batch per expert."""
        rows = self.dataset.newest(self.new_since_update)
        if len(rows):
            data = self.dataset
            mean, value = self.expert_labels(data.obs[rows], data.task[rows],
                                             values=self.distills_critic)
            data.expert_mean[rows] = mean.numpy()
            if value is not None:
                data.expert_value[rows] = value.numpy()

    def feed_normalizers(self, obs: Tensor) -> None:
        """The policy's normaliser, and the critic's where it is distilled, take in ``obs``."""
        if self.distills_critic:
            super().feed_normalizers(obs)
        else:
            self.policy.update_normalizer(obs)

    def update(self) -> dict[str, float]:
        cfg = self.config
        self.label_gathered()
        self.update_normalizers()
        size, per_pass = len(self.dataset), min(self.new_since_update, len(self.dataset))
        if per_pass == 0:
            per_pass = size
        mb = min(cfg.minibatch_size, per_pass)
        lr = cfg.lr_at(self.updates)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        rows: dict[str, list[float]] = {"loss": [], "action_mse": [], "value_mse": [], "kl": []}
        task_sq = np.zeros(len(self.tasks))
        task_n = np.zeros(len(self.tasks))
        clipped = (self.policy_params, self.value_params) if self.distills_critic \
            else (self.policy_params,)
        for _ in range(cfg.epochs if mb else 0):
            perm = self.rng.permutation(size)[:per_pass]
            for start in range(0, per_pass - mb + 1, mb):
                batch = self.dataset.batch(perm[start:start + mb])
                with update_precision(cfg.update_dtype):
                    out = self.losses(batch)
                self.optimizer.zero_grad(set_to_none=True)
                out["loss"].backward()
                if cfg.max_grad_norm:
                    for params in clipped:
                        torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                self.optimizer.step()  # a critic without gradients is not stepped
                self.grad_steps += 1
                for k in rows:
                    if k in out:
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
            lr=lr,
            beta=self.beta,  # the values the rollout just learned from was gathered under
            noise=self.noise,
            expert_fraction=self.expert_actions / gathered if gathered else float("nan"),
        )
        self.count_update()
        self.expert_actions = 0
        if not cfg.dataset_size:
            self.dataset.clear()
        stats.update(updates=float(self.updates), grad_steps=float(self.grad_steps),
                     dataset_size=float(size), env_steps=float(self.env_steps))
        check_finite(stats, [k for k in ("loss", "action_mse", "value_mse") if rows[k]],
                     "distillation")
        return stats

    # --- persistence ---------------------------------------------------------------------------

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"optimizer": self.optimizer}

    def extra_state(self) -> dict[str, Any]:
        return {"tasks": list(self.tasks), "env_tasks": list(self.env_tasks),
                **super().extra_state()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if list(state["tasks"]) != list(self.tasks) or list(state["env_tasks"]) != list(
                self.env_tasks):
            raise ValueError(f"distillation state is for tasks {list(state['tasks'])} on envs "
                             f"{list(state['env_tasks'])}; this learner has {list(self.tasks)} "
                             f"on {list(self.env_tasks)}")
        super().load_state_dict(state)

    def load_extra_state(self, state) -> None:
        super().load_extra_state(state)
        self._pending = False
