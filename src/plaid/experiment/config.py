"""The experiment config: the task order, the budget of each role of stage, the base training
config every stage starts from, and how each stage's policy is scored.

    config = load_experiment("plaid")            # a preset shipped in plaid/configs/
    config = load_experiment("my_grid.yaml")     # or a YAML file of ExperimentConfig fields

One YAML file holds everything a curriculum needs (see ``src/plaid/configs/*.yaml``); unknown keys,
wrong types and unknown tasks, methods or stage names are errors that name the field, raised
before any work starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from plaid.config import ConfigError, check_seed, from_dict, load_yaml, read_yaml
from plaid.limits import MAX_EPISODE_SECONDS, MAX_EPISODES, MAX_SEEDS, check_at_most
from plaid.physics.terrain import terrain_spec
from plaid.train.config import TrainConfig

METHODS: tuple[str, ...] = ("plaid", "multitasker", "parallel", "tl-only", "tl-only-distill")
"""PLAiD and the paper's baselines (TL-Only with and without its final distillation)."""

METHOD_LABELS = {"plaid": "PLAiD", "multitasker": "MultiTasker", "parallel": "Parallel",
                 "tl-only": "TL-Only", "tl-only-distill": "TL-Only (with Distill)"}

ZERO_SHOT_TASK = "mixed"
"""Scored after every stage, and never a curriculum task (a distillation's ``routed_tasks`` may
train on its pieces: ``plaid.train.config.TrainConfig.routed_tasks``)."""


@dataclass(frozen=True)
class Budget:
    """How long a stage trains: the first of the two limits reached ends it."""

    steps: int = 1_000_000
    """Env steps (all envs together)."""
    minutes: float = 0.0
    """Minutes of training, evaluation excluded (0: no limit). A step budget gives the same
    result on every machine; a minute budget does not."""

    def __post_init__(self) -> None:
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 1:
            raise ValueError(f"steps must be an integer >= 1, got {self.steps!r}")
        if not self.minutes >= 0:
            raise ValueError(f"minutes must be >= 0, got {self.minutes!r}")


INTERMEDIATE_SCORING = ("all", "learned", "experts")
SCORE_AT = ("stage", "end")


@dataclass(frozen=True)
class StageEval:
    """How every stage's policy is scored on every task (the task x stage matrix)."""

    episodes: int = 10
    """Episodes per task, each on its own terrain."""
    final_episodes: int = 30
    """Episodes per task for the last stage of every chain (the final policy, whose success and
    fall rate get 95 % intervals): enough to tell a 10 % fall rate from a 30 % one."""
    success_fraction: float = 0.8
    """An episode succeeds when it covers this fraction of target_speed x ``seconds`` (80 m in
    100 s at 1 m/s) without falling."""
    seconds: float = 100.0
    """Length of each episode (s), the paper's 100 s."""
    seed: int = 2000
    """Seed of the terrains and starts; differs from the training evaluations' (which choose the
    ``best`` checkpoint), so the reported scores are not the ones the choice was made on."""
    checkpoint: str = "best"
    """Which checkpoint of a stage is its policy (and the next stage's start): best or latest."""
    intermediate: str = "all"
    """What a stage that is not a chain's last is scored on: ``all`` the evaluation tasks (the
    whole task x stage matrix, zero-shot cells included); ``learned``: only the tasks it was
    trained on (an expert its own task, a distillation every task so far); or ``experts``: only
    the cells that forgetting and each expert's bar are computed from, each stage that learns a
    new task on that task (the stages between, distillations, are not scored). A chain's final
    policy is always scored on every task."""
    score_at: str = "stage"
    """When stages are scored: ``stage``, each as it finishes (its ``result.json`` has its
    scores at once); ``end``, every stage of the run in one pass after its last stage, each
    stage's episodes a block of their own with the same numbers, so that the per-step costs of
    a pass are paid once, not once per stage (``plaid.experiment.stage.score_stages``)."""

    def __post_init__(self) -> None:
        for name in ("episodes", "final_episodes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if not 0.0 <= self.success_fraction <= 1.0:
            raise ValueError(f"success_fraction must be in [0, 1], got {self.success_fraction!r}")
        check_seed(self.seed, "seed")
        if not self.seconds > 0:
            raise ValueError(f"seconds must be > 0, got {self.seconds!r}")
        for name in ("episodes", "final_episodes"):
            check_at_most(f"evaluation.{name}", getattr(self, name), MAX_EPISODES)
        check_at_most("evaluation.seconds", self.seconds, MAX_EPISODE_SECONDS)
        if self.checkpoint not in ("best", "latest"):
            raise ValueError(f"checkpoint must be 'best' or 'latest', got {self.checkpoint!r}")
        if self.score_at not in SCORE_AT:
            raise ValueError(f"score_at must be one of {', '.join(SCORE_AT)}, got "
                             f"{self.score_at!r}")
        if self.intermediate not in INTERMEDIATE_SCORING:
            raise ValueError(f"intermediate must be one of {', '.join(INTERMEDIATE_SCORING)}, "
                             f"got {self.intermediate!r}")


@dataclass(frozen=True)
class ClusterConfig:
    """How stages run on the Ray backend (``plaid experiment --backend ray``)."""

    cpus_per_stage: int = 2
    """CPUs each stage asks Ray for (its physics and PyTorch threads)."""
    retries: int = 2
    """Times a stage whose worker died is run again (resuming from its last checkpoint)."""

    def __post_init__(self) -> None:
        for name, low in (("cpus_per_stage", 1), ("retries", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")


@dataclass(frozen=True)
class ExperimentConfig:
    """A curriculum and its baselines. Every field can be set from YAML."""

    tasks: tuple[str, ...] = ("flat", "incline", "steps", "slopes", "gaps")
    """The skills, in the order they are learned (terrain names; registered terrains too)."""
    blind_tasks: tuple[str, ...] = ("flat", "incline")
    """Tasks learned without terrain input while nothing before them in the chain could see;
    every other stage, and every distilled student, is sighted (a blind start gets the terrain
    inputs by input injection)."""
    methods: tuple[str, ...] = ("plaid",)
    """Methods ``plaid experiment`` runs when ``--methods`` is not given."""
    seeds: tuple[int, ...] = (0,)
    """Seeds ``plaid experiment`` runs when ``--seeds`` is not given."""
    first: Budget = Budget(steps=1_000_000)
    """RL from scratch: the first task, and each of Parallel's experts."""
    transfer: Budget = Budget(steps=1_200_000)
    """Each transfer-learning stage (PLAiD, TL-Only)."""
    multitask: Budget = Budget(steps=1_200_000)
    """Each MultiTasker stage (RL over all the tasks so far)."""
    distill: Budget = Budget(steps=600_000)
    """Each distillation."""
    train: TrainConfig = TrainConfig()
    """The training config every stage starts from; each stage sets its own task(s), algo (ppo,
    or distill), seed, budget, init, experts and net.kind."""
    stages: dict = field(default_factory=dict)
    """Per-stage overrides of ``train`` fields, by stage name (dotted keys or nested mappings):
    ``{tl_gaps: {total_steps: 2000000}, distill_gaps: {distill.lr: 1e-4}}``."""
    evaluation: StageEval = StageEval()
    workers: int = 1
    """Stages run at once by the local backend, the cores shared between them."""
    cluster: ClusterConfig = ClusterConfig()

    def __post_init__(self) -> None:
        if not self.tasks:
            raise ValueError("tasks must name at least one task")
        if len(set(self.tasks)) != len(self.tasks):
            raise ValueError(f"tasks must not repeat a task, got {list(self.tasks)}")
        for name in ("tasks", "blind_tasks"):
            for task in getattr(self, name):
                if task == ZERO_SHOT_TASK:
                    raise ValueError(f"{name}: {ZERO_SHOT_TASK!r} is the zero-shot test, scored "
                                     f"after every stage; it cannot be trained on")
                try:
                    terrain_spec(task)
                except ValueError as err:
                    raise ValueError(f"{name}: {err}") from None
        check_methods(self.methods, "methods")
        if not self.seeds:
            raise ValueError("seeds must name at least one seed")
        check_at_most("seeds (their number)", len(self.seeds), MAX_SEEDS)
        for seed in self.seeds:
            check_seed(seed, "seeds")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {self.workers!r}")
        if self.evaluation.seed == self.train.eval_seed or self.evaluation.seed in self.seeds:
            raise ValueError(f"evaluation.seed {self.evaluation.seed} must differ from the "
                             f"training evaluations' (train.eval_seed {self.train.eval_seed}) "
                             f"and from the training seeds {list(self.seeds)}, so that stages "
                             f"are scored on terrains they were not chosen or trained on")
        for stage, overrides in self.stages.items():
            if not isinstance(overrides, dict):
                raise ValueError(f"stages.{stage}: expected a mapping of training fields, got "
                                 f"{overrides!r}")

    def budget(self, role: str) -> Budget:
        """The budget of a stage that learns as ``role`` (``Stage.role``)."""
        return {"rl": self.first, "tl": self.transfer, "multitask": self.multitask,
                "distill": self.distill}[role]

    @property
    def eval_tasks(self) -> tuple[str, ...]:
        """Columns of the task x stage matrix: the tasks, then the zero-shot ``mixed``."""
        return tuple(self.tasks) + (ZERO_SHOT_TASK,)


def check_methods(methods, where: str = "--methods") -> tuple[str, ...]:
    methods = tuple(methods)
    if not methods:
        raise ValueError(f"{where} must name at least one method of {', '.join(METHODS)}")
    for m in methods:
        if m not in METHODS:
            raise ValueError(f"{where}: unknown method {m!r}; the methods are "
                             f"{', '.join(METHODS)}")
    return methods


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"0-4"`` -> (0, 1, 2, 3, 4); ``"0,2,5"`` -> (0, 2, 5); ranges and lists combine."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part[1:]:
                lo, hi = part.split("-", 1) if not part.startswith("-") else (part, "")
                lo, hi = int(lo), int(hi)
                if hi < lo:
                    raise ValueError(f"--seeds {text!r}: the range {part} runs backwards; "
                                     f"write {hi}-{lo}")
                if len(seeds) + hi - lo + 1 > MAX_SEEDS:
                    raise ValueError(f"--seeds {text!r}: at most {MAX_SEEDS:,} seeds in one "
                                     f"experiment (plaid's bound, docs/LIMITS.md)")
                seeds += range(lo, hi + 1)
            else:
                seeds.append(int(part))
    except ValueError as err:
        if "backwards" in str(err) or "at most" in str(err):
            raise
        raise ValueError(f"--seeds {text!r}: expected seeds like 0-4 or 0,1,3") from None
    for seed in seeds:
        check_seed(seed, f"--seeds {text!r}")
    check_at_most(f"--seeds {text!r}: the number of seeds", len(seeds), MAX_SEEDS)
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {text!r} repeats a seed")
    return tuple(seeds)


PRESETS_PACKAGE = "plaid.configs"


def presets() -> list[str]:
    """Names of the experiment presets shipped with plaid."""
    return sorted(p.name[:-5] for p in resources.files(PRESETS_PACKAGE).iterdir()
                  if p.name.endswith(".yaml"))


def load_experiment(source: str | Path) -> ExperimentConfig:
    """A preset by name, or a YAML file of :class:`ExperimentConfig` fields."""
    path = Path(source)
    if not path.is_file():
        if str(source) not in presets():
            raise ConfigError(f"{source}: no such file, and not a preset ({', '.join(presets())})")
        path = Path(str(resources.files(PRESETS_PACKAGE) / f"{source}.yaml"))
    try:
        if read_yaml(path) == {}:  # not the default experiment by accident: it runs for hours
            raise ConfigError("the file sets no field; name a preset for a preset's "
                              f"experiment ({', '.join(presets())})")
        return load_yaml(path, ExperimentConfig)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None


def replace(config: ExperimentConfig, **changes) -> ExperimentConfig:
    """``config`` with fields replaced, validated again (through :func:`from_dict`)."""
    from plaid.config import to_dict

    data = to_dict(config)
    data.update(to_dict(changes))
    return from_dict(ExperimentConfig, data)


__all__ = ["Budget", "ClusterConfig", "ExperimentConfig", "StageEval", "METHODS", "METHOD_LABELS",
           "ZERO_SHOT_TASK", "check_methods", "load_experiment", "parse_seeds", "presets",
           "replace"]
