"""The training run's settings (:class:`TrainConfig`), without torch: a run's config can be read,
checked and compared without importing the learners, the networks or torch (every config it
holds is torch-free too). ``plaid.train.runner`` re-exports everything here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from plaid.algos.config import DistillConfig, PPOConfig, PTDConfig
from plaid.config import check_seed
from plaid.limits import (MAX_EPISODE_SECONDS, MAX_EPISODES, MAX_MINUTES, MAX_NUM_ENVS,
                          MAX_TOTAL_STEPS, check_at_most)
from plaid.envs.config import EnvConfig
from plaid.networks.config import NetConfig
from plaid.physics.terrain import terrain_spec

ALGOS = ("ppo", "ptd", "cacla", "distill")
ALGO_ALIASES: dict[str, str] = {"cacla": "ptd"}
"""Other names of a learner (alias -> name): the paper calls its positive-TD actor-critic CACLA."""

EVAL_TERRAINS = ("fresh", "fixed")
"""What :attr:`TrainConfig.eval_terrains` allows."""
STOP_RULES = ("streak", "pooled", "confirm")
"""What :attr:`TrainConfig.stop_rule` allows."""


def evaluation_seed(seed: int, index: int) -> int:
    """The terrain seed of training evaluation ``index`` (0-based) under ``eval_terrains:
    fresh``: ``seed`` itself for the first, then a 32-bit seed drawn from ``(seed, index)`` (a
    small integer such as a scoring seed one time in millions at most; the tests check the
    first hundred)."""
    if index == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


RUNTIME_FIELDS = ("torch_threads", "physics_threads", "checkpoint_seconds")
"""Fields that change how fast a run goes, not what it computes: a run may resume with others."""


@dataclass(frozen=True)
class TrainConfig:
    """A training run. Every field can be set from YAML or ``plaid train --set a.b=value``."""

    task: str = "flat"
    """Terrain to learn on."""
    algo: str = "ppo"
    """ppo, or ptd (the paper's positive-TD actor-critic; cacla is an alias)."""
    seed: int = 0
    """Seeds the networks, the exploration and every env's terrain and start."""
    num_envs: int = 64
    """Bipeds simulated in parallel."""
    total_steps: int = 2_000_000
    """Budget in env steps (all envs together)."""
    minutes: float = 0.0
    """Budget in minutes of training (evaluation excluded); 0 for none. The first budget reached
    ends the run."""
    env: EnvConfig = EnvConfig(episode_seconds=15.0, action_mode="residual")
    """The task; training episodes are shorter than the 100 s of evaluation."""
    net: NetConfig = NetConfig()
    """Policy and value networks (the paper's 512 x 256 blind MLP by default)."""
    ppo: PPOConfig = PPOConfig()
    ptd: PTDConfig = PTDConfig()
    """The paper's positive-TD actor-critic (algo ptd or cacla)."""
    eval_every: int = 250_000
    """Env steps between evaluations (0: only at the end)."""
    eval_episodes: int = 10
    """Episodes per evaluation, each on its own fixed terrain. 0: no evaluation at all, not
    even at the end, and ``best`` is the final weights (for a stage whose policy is scored
    right after, as an experiment's are: a distillation, whose one evaluation at the end would
    choose nothing)."""
    eval_seconds: float = 100.0
    """Length of an evaluation episode (s)."""
    eval_seed: int = 1000
    """Seed of the evaluation terrains and starts."""
    eval_terrains: str = "fresh"
    """``fresh``: each training evaluation on its own terrains (the first on ``eval_seed``'s,
    the k-th on :func:`evaluation_seed` ``(eval_seed, k)``'s), so that ``stop_patience``
    evaluations in a row are that many times ``eval_episodes`` distinct terrains; ``fixed``:
    every evaluation on ``eval_seed``'s (the same few terrains, which a lucky policy can cross
    twice in a row)."""
    success_fraction: float = 0.8
    """An evaluation episode succeeds when it covers this fraction of target_speed x its
    length without falling. The ``best`` checkpoint has the highest success, the paper's score
    breaking ties."""
    checkpoint_every: int = 100_000
    """Env steps between checkpoints (written at the first update past each multiple)."""
    checkpoint_seconds: float = 60.0
    """Also write the latest checkpoint after the first update past every this many seconds
    of wall clock (0: only by steps), so that a run killed early loses at most about this much.
    When checkpoints are written does not change what the run computes."""
    stop_success: float = 0.0
    """Stop once the last ``stop_patience`` training evaluations reach this success, as
    ``stop_rule`` says (the skill is learned); the step budget is then a cap. 0: train to the
    budget."""
    stop_patience: int = 2
    """Evaluations that the stopping rule looks at: the last this many."""
    stop_rule: str = "streak"
    """How ``stop_patience`` evaluations decide that a skill is learned. ``streak``: each of
    them reaches ``stop_success`` (with 5 episodes each and 0.9, every one of 10 episodes
    succeeds); ``pooled``: their episodes together do (at least 9 of those 10), the success
    of ``stop_patience`` x ``eval_episodes`` episodes, so that one fall in an evaluation does
    not hold a learned skill for two more; ``confirm``: an evaluation that reaches
    ``stop_success`` is repeated at once, on ``stop_patience - 1`` more evaluations' fresh
    terrains, with the same weights, and the skill is learned when all of that policy's
    episodes together reach it (with 5 episodes, 3 evaluations and 0.9: 14 of 15). The
    repeats test one policy, where ``streak`` and ``pooled`` ask policies an update apart; they
    do not choose ``best``. Needs ``eval_terrains: fresh``."""
    torch_threads: int = 2
    """Threads for PyTorch."""
    physics_threads: int = 0
    """Threads for mujoco.batch (0: all cores)."""
    init: str = ""
    """Run directory or checkpoint to start from (transfer learning); a blind init becomes
    sighted by input injection when net.kind is sighted."""
    init_min_std: float = 0.0
    """Transfer learning: raise the ``init`` policy's action std to at least this, per action
    dimension, before training (0: keep the init's). A distilled student inherits the experts'
    std, which shrinks over the stages (0.14 after four skills, against 0.33 for a flat
    expert), and so explores less on its next skill."""
    clip_init_steps: int = 0
    """A fresh policy (no ``init``) starts at the clip: before training, its mean is fitted to
    the actions that target the clip's pose (``BipedVectorEnv.reference_actions``) on this many
    env steps, gathered by acting with those actions plus noise (``plaid.train.clip_init``);
    0: off. With absolute actions an untrained mean targets the middle of every joint's range;
    fitted, it starts where a residual policy does."""
    clip_init_epochs: int = 10
    """Passes over the gathered steps in the clip fit."""
    tasks: tuple[str, ...] = ()
    """Several tasks at once: the envs are split across these terrains in turn (MultiTasker,
    distillation), and every evaluation scores each of them; empty: ``task`` alone."""
    task_weights: dict = field(default_factory=dict)
    """Several tasks: task -> its share of the envs, relative to the others (default 1 each).
    Tasks that are not in ``tasks`` are ignored, so one setting can serve every stage of an
    experiment. Evaluation scores every task alike, whatever its weight."""
    routed_tasks: tuple[str, ...] = ()
    """algo distill: tasks beside ``tasks`` whose terrain is made of other tasks' pieces
    (``mixed``, with its ``terrains`` set in ``env.training.terrains``), on envs of their own
    (``task_weights`` applies), with no expert of their own: each state is labelled by the
    expert of the piece under the biped (``incline``'s on an incline, ``gaps``' on gaps), so
    that the student learns where two skills meet. Empty: every task has its expert."""
    experts: dict = field(default_factory=dict)
    """algo distill: task -> run directory or checkpoint of that task's expert."""
    distill: DistillConfig = DistillConfig()

    def __post_init__(self) -> None:
        terrain_spec(self.task)
        for name in ("seed", "eval_seed"):
            check_seed(getattr(self, name), name)
        if self.algo not in ALGOS:
            raise ValueError(f"algo {self.algo!r} is not one of {', '.join(ALGOS)}")
        if not self.checkpoint_seconds >= 0:
            raise ValueError(f"checkpoint_seconds must be >= 0, got {self.checkpoint_seconds}")
        if not self.init_min_std >= 0:
            raise ValueError(f"init_min_std must be >= 0 (0: keep the init's std), got "
                             f"{self.init_min_std}")
        if self.clip_init_steps < 0 or self.clip_init_epochs < 1:
            raise ValueError(f"clip_init_steps must be >= 0 and clip_init_epochs >= 1, got "
                             f"{self.clip_init_steps} and {self.clip_init_epochs}")
        if self.clip_init_steps and (self.init or self.algo == "distill"):
            raise ValueError("clip_init_steps fits a fresh policy; a run with an init "
                             "(transfer learning) or a distillation starts from its networks")
        if self.eval_terrains not in EVAL_TERRAINS:
            raise ValueError(f"eval_terrains must be one of {', '.join(EVAL_TERRAINS)}, got "
                             f"{self.eval_terrains!r}")
        if not 0.0 <= self.stop_success <= 1.0:
            raise ValueError(f"stop_success must be in [0, 1], got {self.stop_success}")
        for name in ("num_envs", "total_steps", "checkpoint_every", "torch_threads",
                     "stop_patience"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        check_at_most("num_envs", self.num_envs, MAX_NUM_ENVS)
        check_at_most("total_steps", self.total_steps, MAX_TOTAL_STEPS)
        if isinstance(self.eval_episodes, bool) or not isinstance(self.eval_episodes, int) \
                or self.eval_episodes < 0:
            raise ValueError(f"eval_episodes must be an integer >= 0 (0: no evaluation), got "
                             f"{self.eval_episodes!r}")
        if self.stop_rule not in STOP_RULES:
            raise ValueError(f"stop_rule must be one of {', '.join(STOP_RULES)}, got "
                             f"{self.stop_rule!r}")
        if self.stop_rule == "confirm" and self.eval_terrains != "fresh":
            raise ValueError("stop_rule 'confirm' evaluates the same weights again on other "
                             "terrains: it needs eval_terrains 'fresh', got "
                             f"{self.eval_terrains!r}")
        if self.stop_success and not self.eval_episodes:
            raise ValueError("stop_success needs training evaluations; eval_episodes is 0")
        if self.minutes < 0 or self.eval_every < 0:
            raise ValueError("minutes and eval_every must be >= 0")
        for task in self.tasks:
            terrain_spec(task)
        self._check_routed()
        if self.algo == "distill":
            missing = sorted(set(self.all_tasks) - set(self.experts) - set(self.routed_tasks))
            if missing:
                raise ValueError(f"algo distill needs an expert for every task; experts lacks "
                                 f"{', '.join(missing)}")
        for task, weight in self.task_weights.items():
            try:
                terrain_spec(task)
            except ValueError as e:
                raise ValueError(f"task_weights: {e}") from None
            if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0:
                raise ValueError(f"task_weights.{task} must be a number > 0, got {weight!r}")
        if len(self.all_tasks) > self.num_envs:
            raise ValueError(f"num_envs ({self.num_envs}) must be at least the number of tasks "
                             f"({len(self.all_tasks)})")
        empty = sorted(set(self.all_tasks) - set(self.env_tasks()))
        if empty:
            raise ValueError(f"task_weights leave {', '.join(empty)} without an env on "
                             f"{self.num_envs} envs; raise their weight or num_envs")
        if not 0.0 <= self.success_fraction <= 1.0:
            raise ValueError(f"success_fraction must be in [0, 1], got {self.success_fraction}")
        if not self.eval_seconds * self.env.control_hz >= 1:
            raise ValueError(f"eval_seconds must last at least one control step "
                             f"(1/{self.env.control_hz:g} s), got {self.eval_seconds}")
        check_at_most("eval_seconds", self.eval_seconds, MAX_EPISODE_SECONDS)
        check_at_most("minutes", self.minutes, MAX_MINUTES)
        check_at_most("eval_episodes", self.eval_episodes, MAX_EPISODES)

    def _check_routed(self) -> None:
        """``routed_tasks``: a distillation's, each a terrain of pieces (not in ``tasks``) whose
        every piece is one of ``tasks``."""
        if not self.routed_tasks:
            return
        if self.algo != "distill":
            raise ValueError(f"routed_tasks are labelled by experts: they need algo distill, "
                             f"got {self.algo!r}")
        for task in self.routed_tasks:
            terrain_spec(task)
            pieces = getattr(self.env.terrain_config(task), "terrains", None)
            if task in (self.tasks or (self.task,)) or pieces is None:
                raise ValueError(f"routed_tasks: {task!r} must be a terrain of other terrains' "
                                 f"pieces (mixed) that is not also in tasks")
            own = self.tasks or (self.task,)
            lacking = [p for p in pieces if p not in own]
            if lacking:
                raise ValueError(f"routed_tasks: {task}'s pieces {', '.join(lacking)} are not "
                                 f"tasks of this distillation, so no expert labels them; set "
                                 f"env.training.terrains.{task}.terrains to some of "
                                 f"{', '.join(own)}")

    def check_budget(self) -> None:
        """``ValueError`` unless ``total_steps`` reaches the learner's first update (a new run
        checks it: one that would learn nothing is refused before any work)."""
        if self.total_steps < self.first_update_steps:
            raise ValueError(f"total_steps {self.total_steps:,} is less than the "
                             f"{self.first_update_steps:,} env steps of {self.algo}'s first "
                             f"update ({self._update_size()}): the run would learn nothing")

    @property
    def first_update_steps(self) -> int:
        """Env steps (all envs together) that the run takes before its learner first updates."""
        if self.algo in ("ptd", "cacla"):
            return max(self.ptd.steps_per_update * self.num_envs, self.ptd.warmup_steps,
                       self.ptd.batch_size)
        section = self.distill if self.algo == "distill" else self.ppo
        return section.num_steps * self.num_envs

    def _update_size(self) -> str:
        if self.algo in ("ptd", "cacla"):
            return (f"num_envs x ptd.steps_per_update, at least ptd.warmup_steps and "
                    f"ptd.batch_size")
        return f"num_envs {self.num_envs} x {'distill' if self.algo == 'distill' else 'ppo'}" \
               f".num_steps"

    @classmethod
    def prepare_dict(cls, data: dict) -> dict:
        """For ``plaid.config.from_dict``: the env's terrain is the run's task, so that
        ``env.terrain_params`` (YAML, ``--set``, an experiment's stage overrides) are checked
        against the task's terrain, not the default's."""
        env = data.get("env")
        if isinstance(env, dict) and "task" in data:
            data["env"] = dict(env, terrain=data["task"])
        return data

    @property
    def env_config(self) -> EnvConfig:
        return dataclasses.replace(self.env, terrain=self.task)

    @property
    def all_tasks(self) -> tuple[str, ...]:
        """The tasks trained and evaluated: ``tasks``, or ``(task,)``, then ``routed_tasks``."""
        return (tuple(self.tasks) or (self.task,)) + tuple(self.routed_tasks)

    def env_tasks(self) -> list[str]:
        """The terrain of each env: the tasks interleaved, each on a share of the envs in
        proportion to its weight (``task_weights``; equal weights give the tasks in turn).

        Smooth weighted round-robin: at each env every task gains its weight in credit, the task
        with the most credit (the first of a tie) takes the env and pays the total weight."""
        tasks = self.all_tasks
        weights = [float(self.task_weights.get(t, 1.0)) for t in tasks]
        total = sum(weights)
        credit = [0.0] * len(tasks)
        out = []
        for _ in range(self.num_envs):
            credit = [c + w for c, w in zip(credit, weights)]
            k = max(range(len(tasks)), key=lambda j: credit[j])
            credit[k] -= total
            out.append(tasks[k])
        return out
