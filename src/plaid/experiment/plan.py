"""Curricula as chains of stages, and each stage as a training config.

A method is a chain of stages over the tasks ``t0, t1, ...`` (stage names in brackets):

* **PLAiD**: RL on t0 [rl_t0]; then for each next task, transfer learning from the newest policy
  [tl_t] and a distillation of all tasks so far into one sighted student that starts from the
  new expert [distill_t]: the old tasks are labelled by the previous distilled policy (or the
  first expert), the new one by its expert. At most two policies are held besides the student.
* **MultiTasker**: [rl_t0]; then for each next task one RL run over all tasks so far, the envs
  split across them, started from the previous MultiTasker [multi_t].
* **Parallel**: every task from scratch [rl_t], then one distillation of them all [distill_all],
  started from the last expert.
* **TL-Only**: [rl_t0], then sequential transfer learning [tl_t], no distillation.
* **TL-Only (with Distill)**: TL-Only, then one distillation of all its experts [distill_all].

A stage is identified by what it computes: its key hashes its effective training config
(:mod:`plaid.train.effective`: the learner section it reads, ``auto`` as this CPU's dtype, no
field at its neutral value), with the stages it starts from and learns from replaced by their
own keys. Identical stages of different methods
(every method's ``rl_t0``; PLAiD's and TL-Only's ``tl_t1``) are therefore one stage, run once,
and its directory name ``<name>-s<seed>-<key>`` does not depend on where the experiment lives.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from plaid.config import ConfigError, apply_overrides, is_leaf
from plaid.experiment.config import ExperimentConfig, check_methods
from plaid.train.config import TrainConfig
from plaid.train.effective import effective_config, resolved

@dataclass(frozen=True)
class Stage:
    """One unit of a chain: a training run that starts from ``init`` (a stage of the same
    chain, or nothing) and, when it distils, learns from ``experts`` (task -> stage name)."""

    name: str
    role: str
    """How it learns: ``rl`` (from scratch), ``tl`` (transfer), ``multitask`` or ``distill``."""
    tasks: tuple[str, ...]
    new_task: str | None = None
    """The task this stage learns first (None for a distillation)."""
    init: str | None = None
    experts: tuple[tuple[str, str], ...] = ()
    sighted: bool = False


def plan(method: str, config: ExperimentConfig) -> list[Stage]:
    """The chain of stages of ``method`` over ``config.tasks``."""
    check_methods([method])
    tasks = tuple(config.tasks)
    blind = set(config.blind_tasks)
    first = Stage(f"rl_{tasks[0]}", "rl", (tasks[0],), tasks[0], sighted=tasks[0] not in blind)
    chain = [first]
    if method == "parallel":
        chain += [Stage(f"rl_{t}", "rl", (t,), t, sighted=t not in blind) for t in tasks[1:]]
        return chain + _distill_all(chain)
    for i, task in enumerate(tasks[1:], start=1):
        prev = chain[-1]
        sighted = prev.sighted or task not in blind
        if method == "multitasker":
            chain.append(Stage(f"multi_{task}", "multitask", tasks[:i + 1], task, prev.name,
                               sighted=sighted))
            continue
        tl = Stage(f"tl_{task}", "tl", (task,), task, prev.name, sighted=sighted)
        chain.append(tl)
        if method == "plaid":
            experts = tuple((t, prev.name) for t in tasks[:i]) + ((task, tl.name),)
            chain.append(Stage(f"distill_{task}", "distill", tasks[:i + 1], None, tl.name,
                               experts, sighted=True))
    if method == "tl-only-distill":
        chain += _distill_all(chain)
    return chain


def _distill_all(chain: list[Stage]) -> list[Stage]:
    experts = tuple((s.new_task, s.name) for s in chain if s.new_task is not None)
    if len(experts) < 2:
        return []
    return [Stage("distill_all", "distill", tuple(t for t, _ in experts), None, chain[-1].name,
                  experts, sighted=True)]


@dataclass(frozen=True)
class StageJob:
    """A stage ready to run: where it lives, what it trains, what it waits for."""

    stage: Stage
    seed: int
    key: str
    dir: Path
    config: TrainConfig
    depends: tuple[Path, ...]
    eval_tasks: tuple[str, ...]
    """The tasks its policy is scored on (``StageEval.intermediate``; every one when final)."""
    final: bool = False
    """The last stage of a chain: its policy is scored on ``StageEval.final_episodes``."""

    @property
    def label(self) -> str:
        return f"{self.stage.name} (seed {self.seed})"

    def describe(self) -> dict:
        """The stage's entry in ``grid.json``."""
        s = self.stage
        return {"name": s.name, "role": s.role, "tasks": list(s.tasks), "new_task": s.new_task,
                "dir": f"stages/{self.dir.name}", "key": self.key}


def stage_config(stage: Stage, seed: int, config: ExperimentConfig, init: str = "",
                 experts: dict[str, str] | None = None) -> TrainConfig:
    """The training config of ``stage``: the experiment's ``train`` with the stage's task(s),
    learner, seed, budget, network kind, start and experts, then its ``stages`` overrides."""
    base = config.train
    budget = config.budget(stage.role)
    fields = {
        "task": stage.tasks[0],
        "tasks": stage.tasks if len(stage.tasks) > 1 else (),
        "algo": "distill" if stage.role == "distill" else base.algo,
        "seed": seed,
        "total_steps": budget.steps,
        "minutes": budget.minutes,
        "init": init,
        "experts": dict(experts or {}),
        "net": dataclasses.replace(base.net, kind="sighted" if stage.sighted else "blind"),
    }
    if base.algo == "distill":
        raise ConfigError("train.algo: the RL stages need an RL learner (ppo, ptd or cacla), "
                          "got 'distill'")
    overrides = config.stages.get(stage.name, {})
    try:
        return apply_overrides(base, _dotted(overrides), fields)
    except ConfigError as err:
        raise ConfigError(f"stages.{stage.name}: {err}") from None


def resolved_experiment(config: ExperimentConfig) -> ExperimentConfig:
    """``config`` with every ``update_dtype: auto`` (``train``'s and the ``stages``
    overrides') as the dtype it means on this CPU (:func:`plaid.train.effective.resolved`).

    An experiment directory records the resolved config: the same command on a CPU where
    ``auto`` means another dtype then differs from it in ``update_dtype``, and is refused before
    any work, where it would otherwise start other stages beside the directory's own."""
    def resolve(mapping: dict) -> dict:
        out = {}
        for k, v in mapping.items():
            if not is_leaf(k, v):
                out[k] = resolve(v)
            elif k.rsplit(".", 1)[-1] == "update_dtype" and v == "auto":
                from plaid.algos.base import resolve_update_dtype

                out[k] = resolve_update_dtype(v)
            else:
                out[k] = v
        return out

    stages = {name: resolve(overrides) for name, overrides in config.stages.items()}
    if stages == config.stages and resolved(config.train) is config.train:
        return config
    return dataclasses.replace(config, train=resolved(config.train), stages=stages)


def _dotted(mapping: dict, prefix: str = "") -> list[str]:
    """``{a: {b: 1}, c.d: 2}`` -> ``["a.b=1", "c.d=2"]`` (values as YAML flow text)."""
    out = []
    for k, v in mapping.items():
        if not is_leaf(k, v):
            out += _dotted(v, f"{prefix}{k}.")
        else:
            out.append(f"{prefix}{k}={json.dumps(v)}")
    return out


def stage_key(config: TrainConfig, stage: Stage, upstream: dict[str, str]) -> str:
    """A hash of what ``stage`` computes: its effective config
    (:func:`plaid.train.effective.effective_config`), with the stages it starts from and learns
    from as their keys (``upstream`` maps their names to them)."""
    data = effective_config(config)
    data["init"] = upstream.get(stage.init, "")
    data["experts"] = {t: upstream[s] for t, s in stage.experts}
    blob = json.dumps({"stage": [stage.name, stage.role, list(stage.tasks)], "train": data},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:10]


def _intermediate_tasks(stage: Stage, config: ExperimentConfig) -> tuple[str, ...]:
    """What ``stage`` is scored on when it is not a chain's last (``StageEval.intermediate``)."""
    mode = config.evaluation.intermediate
    if mode == "all":
        return tuple(config.eval_tasks)
    if mode == "learned":
        return tuple(stage.tasks)
    return (stage.new_task,) if stage.new_task is not None else ()


def chain_jobs(method: str, seed: int, config: ExperimentConfig, out: Path) -> list[StageJob]:
    """The jobs of one (method, seed) chain, with their directories under ``out/stages``."""
    checkpoint = config.evaluation.checkpoint
    jobs: dict[str, StageJob] = {}
    keys: dict[str, str] = {}
    for stage in plan(method, config):
        def source(name: str) -> str:
            return str(jobs[name].dir / "checkpoints" / f"{checkpoint}.pt")

        # "auto" resolved here, where the key is made: a stage resumed or retried on another
        # kind of CPU computes what its key says
        train = resolved(stage_config(stage, seed, config,
                                      init=source(stage.init) if stage.init else "",
                                      experts={t: source(s) for t, s in stage.experts}))
        key = stage_key(train, stage, keys)
        keys[stage.name] = key
        used = ([stage.init] if stage.init else []) + [s for _, s in stage.experts]
        jobs[stage.name] = StageJob(stage, seed, key, out / "stages" / f"{stage.name}-s{seed}-{key}",
                                    train, tuple(dict.fromkeys(jobs[n].dir for n in used)),
                                    _intermediate_tasks(stage, config))
    last = jobs[stage.name]  # the final policy: every task
    jobs[stage.name] = dataclasses.replace(last, final=True, eval_tasks=config.eval_tasks)
    return list(jobs.values())


def check_stage_names(config: ExperimentConfig, methods) -> None:
    """Every key of ``config.stages`` must name a stage of one of ``methods``."""
    names = {s.name for m in methods for s in plan(m, config)}
    unknown = sorted(set(config.stages) - names)
    if unknown:
        raise ConfigError(f"stages: no stage named {', '.join(map(repr, unknown))} in "
                          f"{', '.join(methods)}; the stages are {', '.join(sorted(names))}")
