"""The learners' settings: frozen dataclasses without torch, so that a config can be read,
checked and compared (``plaid.train.config``) without importing the learners.

Each is re-exported by its learner's module (``from plaid.algos.ppo import PPOConfig``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

LR_SCHEDULES = ("fixed", "adaptive")
OPTIMIZERS = ("sgd", "adam")
LOSSES = ("mse", "kl")
UPDATE_DTYPES = ("float32", "bfloat16", "auto")


def linear_anneal(start: float, end: float, step: int, steps: int) -> float:
    """``start`` moved linearly to ``end`` over ``steps`` steps, then ``end`` (``end`` at once
    when ``steps`` is 0); a negative ``step`` counts as 0."""
    if steps == 0:
        return float(end)
    frac = min(max(step, 0) / steps, 1.0)
    return float(start + (end - start) * frac)


def check_update_dtype(value: Any, learner: str) -> None:
    """``<learner>.update_dtype`` must be one of :data:`UPDATE_DTYPES`."""
    if value not in UPDATE_DTYPES:
        raise ValueError(f"{learner}.update_dtype {value!r} is not one of {UPDATE_DTYPES}")


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True)
class PPOConfig:
    num_steps: int = 128
    """Env steps per env in each rollout (64 envs: 8192 samples per update)."""
    epochs: int = 3
    """Passes over each rollout: 3 learnt flat in as many samples as 5 and the transfer stages
    in fewer, in 0.6-0.8x the minutes (docs/DECISIONS.md, "Three PPO epochs")."""
    minibatch_size: int = 2048
    """Samples per gradient step."""
    gamma: float = 0.95
    """Discount (the paper's)."""
    lam: float = 0.95
    """GAE lambda."""
    clip: float = 0.2
    """Ratio clip of the surrogate objective."""
    lr: float = 3e-4
    """Adam learning rate (policy and value)."""
    lr_schedule: str = "fixed"
    """fixed, or adaptive: divide or multiply the rate by 1.5 when the KL leaves
    [desired_kl / 2, 2 * desired_kl]."""
    desired_kl: float = 0.01
    """KL the adaptive schedule aims at."""
    max_kl: float = 0.05
    """Stop the update's epochs early once the approximate KL exceeds this (0: never)."""
    max_grad_norm: float = 1.0
    """Gradient norm clip, per network."""
    value_clip: float = 0.0
    """Clip of the value update around the old values (0: no clipping)."""
    entropy_coef: float = 0.0
    """Weight of the entropy bonus."""
    normalize_advantages: bool = True
    """Standardise advantages in each minibatch."""
    policy_average: float = 0.0
    """Polyak average of the policy (0: off). PPO trains and acts with a copy of the policy,
    and after each update the policy that is evaluated and saved moves ``1 - policy_average``
    of the way to it: an exponential average of the trained policy's last ``1 /
    (1 - policy_average)`` updates or so. The training itself is the same either way."""
    update_dtype: str = "float32"
    """Precision of the update's forward and backward passes: float32, or bfloat16 (CPU
    autocast: the layers' products in bfloat16, on the AMX units of CPUs that have them; the
    weights, the optimiser, the advantages and the returns stay float32), or auto: bfloat16 on
    a CPU with native bfloat16 products (AVX-512 BF16 or AMX), float32 elsewhere, where
    bfloat16 is emulated and several times slower. A trainer resolves auto when it starts and
    its run's ``config.yaml`` holds the dtype it used. Acting is float32 either way."""

    def __post_init__(self) -> None:
        for name in ("num_steps", "epochs", "minibatch_size"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"ppo.{name} must be an integer >= 1, got {getattr(self, name)!r}")
        for name in ("gamma", "lam"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"ppo.{name} must be in [0, 1], got {getattr(self, name)}")
        for name in ("clip", "lr", "desired_kl"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ppo.{name} must be > 0, got {getattr(self, name)}")
        if not self.max_grad_norm > 0:
            raise ValueError(f"ppo.max_grad_norm must be > 0, got {self.max_grad_norm}")
        for name in ("max_kl", "value_clip", "entropy_coef"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"ppo.{name} must be >= 0, got {getattr(self, name)}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"ppo.lr_schedule {self.lr_schedule!r} is not one of {LR_SCHEDULES}")
        if not (_number(self.policy_average) and 0.0 <= self.policy_average < 1.0):
            raise ValueError(f"ppo.policy_average must be in [0, 1), got {self.policy_average!r}")
        check_update_dtype(self.update_dtype, "ppo")


@dataclass(frozen=True)
class PTDConfig:
    optimizer: str = "sgd"
    """sgd (with momentum, the paper's) or adam (the released code's)."""
    momentum: float = 0.9
    """SGD momentum (ignored by adam)."""
    actor_lr: float = 1e-3
    """Learning rate of the policy. With SGD (momentum 0.9) the released code's 1e-4 (an Adam
    rate) barely moved the policy in 2 minutes on flat; 1e-3 and 3e-3 both learned, 3e-3 faster
    but less steadily; with the averaged actor 1e-3 walked and kept its balance (one seed each,
    docs/DECISIONS.md, "Positive-TD that keeps walking")."""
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
    max_grad_norm: float = 1.0
    """Gradient norm clip, per network (0: none, the paper)."""
    update_threads: int = 1
    """PyTorch threads for the gradient steps (0: whatever the caller set). Minibatches of 32
    gain nothing from a second thread, and on a busy 2-core machine it made them 30x slower."""
    actor_average: float = 0.999
    """Polyak factor of the acting policy (0: off, the paper). When > 0, CACLA trains a copy of
    the policy, and after each gradient step the policy that acts, is evaluated and is saved
    moves ``1 - actor_average`` of the way to it: an exponential average of the trained actor's
    recent weights, over about ``1 / (1 - actor_average)`` gradient steps. Without it the
    policy fell on every terrain at some evaluation after it first walked; with 0.999 it never
    fell more than once in 10 episodes (docs/DECISIONS.md)."""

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
        if not (isinstance(self.actor_average, (int, float)) and 0.0 <= self.actor_average < 1.0):
            raise ValueError(f"ptd.actor_average must be in [0, 1), got {self.actor_average!r}")
        if not (isinstance(self.max_grad_norm, (int, float)) and self.max_grad_norm >= 0):
            raise ValueError(f"ptd.max_grad_norm must be >= 0, got {self.max_grad_norm!r}")
        if self.batch_size > self.replay_size:
            raise ValueError(f"ptd.batch_size ({self.batch_size}) must be <= ptd.replay_size "
                             f"({self.replay_size})")

    def epsilon(self, grad_steps: int) -> float:
        """Exploration probability after ``grad_steps`` gradient steps."""
        return linear_anneal(self.epsilon_start, self.epsilon_end, grad_steps,
                             self.epsilon_anneal_steps)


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
    """Weight of the critic's regression onto the experts' values; 0: the critic is not
    distilled and stays as it started, weights and normaliser, and the update skips its
    labels, forward and backward passes (the policy learns the same numbers either way: the
    two are separate networks, each with its own clip, in one Adam). For a last distillation,
    whose critic nothing learns from (docs/DECISIONS.md, "The last distillation keeps its
    start's critic")."""
    dataset_size: int = 200_000
    """States the aggregate dataset holds (ring buffer of the newest); 0: the latest rollout."""
    max_grad_norm: float = 1.0
    """Gradient norm clip, per network (0: none)."""
    update_dtype: str = "float32"
    """Precision of the update's forward and backward passes, as ``ppo.update_dtype``: float32,
    bfloat16 (CPU autocast; weights, optimiser and the experts' labels stay float32) or auto."""
    lr_decay_updates: int = 0
    """Updates over which the learning rate falls linearly from ``lr`` towards 0 (update ``u``
    uses ``lr * (1 - u / lr_decay_updates)``, then 0); 0: constant. Set to the stage's number
    of updates, the student ends where its last steps are small."""

    def __post_init__(self) -> None:
        for name in ("num_steps", "epochs", "minibatch_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"distill.{name} must be an integer >= 1, got {v!r}")
        check_update_dtype(self.update_dtype, "distill")
        for name in ("anneal_updates", "dataset_size", "lr_decay_updates"):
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

    def lr_at(self, updates: int) -> float:
        """The learning rate of the update after ``updates`` updates."""
        if not self.lr_decay_updates:
            return float(self.lr)
        return linear_anneal(self.lr, 0.0, updates, self.lr_decay_updates)

    def beta(self, updates: int) -> float:
        """Probability of acting with the expert after ``updates`` updates."""
        return linear_anneal(self.beta_start, self.beta_end, updates, self.anneal_updates)

    def noise(self, updates: int) -> float:
        """Std of the student's exploration noise after ``updates`` updates."""
        return linear_anneal(self.noise_start, self.noise_end, updates, self.anneal_updates)
