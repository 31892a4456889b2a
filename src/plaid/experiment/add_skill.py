"""``plaid add-skill``: one more skill for a finished PLAiD run.

    addition = plan_addition("out/plaid", "pavement")   # checked: nothing moved or written yet
    note = addition.start()                             # the directory becomes the new grid's
    run_grid(addition.grid, 1)                          # TL on the new task, then a distillation
    addition.summary(report)                            # what the old skills lost

The experiment directory becomes PLAiD's over one more task: its ``grid.json`` is kept as
``grid-before-<task>.json`` and its report as ``report-before-<task>/``, and the new grid's
first stages are the old ones (the same keys), which are only scored on the new task. A stopped
add-skill resumes when run again: the kept ``grid-before-<task>.json`` says where it started.

The new skill's transfer stage, ``tl_<task>``, takes the settings given to add-skill (a YAML file
of training-config fields and ``KEY=VALUE`` overrides: :func:`new_stage_settings`); the
distillation after it, ``distill_<task>``, takes the overrides of the experiment's last
distillation, so that the old skills are kept as that recipe kept them (the main job's: 10
epochs over each rollout, gaps on twice the envs, twice the steps). Both are recorded in the
directory's ``experiment.yaml`` and in the stages' keys.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from plaid.config import ConfigError, is_leaf, parse_yaml, read_yaml
from plaid.experiment.config import ExperimentConfig, load_experiment, parse_seeds, replace
from plaid.experiment.grid import Grid, build_grid
from plaid.experiment.manifest import (CONFIG, MANIFEST, final_stage, read_manifest,
                                       recorded_chains, recorded_seeds, set_aside)
from plaid.experiment.stage import read_result


@dataclass
class SkillAddition:
    """One more task for the PLAiD chains of ``out``, planned by :func:`plan_addition`."""

    out: Path
    task: str
    config: ExperimentConfig
    """The experiment as it was, over the tasks learned before."""
    grid: Grid
    """PLAiD's chains over those tasks and ``task``, for ``seeds``."""
    seeds: tuple[int, ...]
    before: dict[int, dict]
    """Each seed's final policy's scores before the new skill."""
    left: list[str]
    """The chains of the directory that leave its report (other methods and seeds)."""
    resuming: bool

    @property
    def backup(self) -> Path:
        return self.out / f"grid-before-{self.task}.json"

    @property
    def old_report(self) -> Path:
        return self.out / f"report-before-{self.task}"

    def start(self) -> str | None:
        """Make the directory the new grid's: its ``grid.json`` and report set aside (once; a
        resumed addition finds them there). Returns a note for the user when chains leave the
        report, else None."""
        if not self.resuming:
            set_aside(self.out, self.backup.name)
            if (self.out / "report").is_dir():
                (self.out / "report").rename(self.old_report)
        if not self.left:
            return None
        return (f"add-skill: the directory becomes PLAiD's over {len(self.grid.config.tasks)} "
                f"tasks; {', '.join(self.left)} (over {len(self.config.tasks)}) leave its "
                f"report. Their chains are kept in {self.backup.name}, the report they were "
                f"in in {self.old_report.name}/")

    def summary(self, report: Path) -> dict:
        """After the grid has run, per seed: the final policy's success, distance, falls and
        score on every task after the new skill (``after``) and before it (``before``, the
        old tasks), the change of each old skill's success (``success_change``, after -
        before) and the new skill's expert on its task (``expert``); and the relative change
        of each old skill's score (``change_of_old_skills``, the paper's measure)."""
        lost, seeds = {}, {}
        tl = {j.seed: j for j in self.grid.jobs if j.stage.name == f"tl_{self.task}"}
        for seed in self.seeds:
            after = read_result(final_stage(self.out, "plaid", seed))["scores"]
            before = self.before[seed]
            expert = (read_result(tl[seed].dir) or {}).get("scores", {}).get(self.task)
            seeds[seed] = {
                "after": {t: _measures(after[t]) for t in self.grid.config.eval_tasks},
                "before": {t: _measures(before[t]) for t in self.config.eval_tasks},
                "success_change": {t: round(after[t]["success"] - before[t]["success"], 4)
                                   for t in self.config.tasks},
                "expert": None if expert is None else _measures(expert),
            }
            lost[seed] = {t: round((after[t]["score"] - before[t]["score"])
                                   / max(before[t]["score"], 1e-9), 4)
                          for t in self.config.tasks}
        kept = {"report": str(self.old_report)} if self.old_report.is_dir() else {}
        return {"task": self.task, "seeds": seeds, "change_of_old_skills": lost,
                "report": str(report), "left_out": self.left,
                "before": {"grid": str(self.backup), **kept}}


MEASURES = ("success", "distance", "fall_rate", "score")
"""What add-skill reports of a policy on a task: the locomotion measures and the paper's score."""


def _measures(scored: dict) -> dict:
    return {m: scored[m] for m in MEASURES}


def new_stage_settings(config_file: str | Path | None = None,
                       sets: list[str] | tuple[str, ...] = ()) -> dict:
    """The new skill's stage overrides: the training-config fields of ``config_file`` (a YAML
    mapping, nested or dotted), then each ``KEY=VALUE`` of ``sets`` (the value read as YAML),
    as dotted keys. A bad file or item is a ``ConfigError`` that names it; the fields
    themselves are checked when the stage is planned."""
    settings: dict = {}
    if config_file is not None:
        try:
            data = read_yaml(config_file)
        except ConfigError as err:
            raise ConfigError(f"--config {config_file}: {err}") from None
        if not isinstance(data, dict):
            raise ConfigError(f"--config {config_file}: expected a mapping of training-config "
                              f"fields, got {type(data).__name__}")
        settings.update(_flat(data))
    for item in sets:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r} must look like field.path=value")
        settings[key.strip()] = parse_yaml(raw, f"--set {item}")
    return settings


def _flat(mapping: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in mapping.items():
        if is_leaf(key, value):
            out[f"{prefix}{key}"] = value
        else:
            out.update(_flat(value, f"{prefix}{key}."))
    return out


def addition_config(config: ExperimentConfig, task: str, settings: dict | None = None
                    ) -> ExperimentConfig:
    """``config`` (PLAiD over the tasks learned so far) over one more ``task``: ``tl_<task>``
    with ``settings`` over any overrides the config gives it, and ``distill_<task>`` with the
    overrides of the config's last distillation."""
    stages = {name: dict(v) for name, v in config.stages.items()}
    last = f"distill_{config.tasks[-1]}"
    if len(config.tasks) > 1 and last in stages and f"distill_{task}" not in stages:
        stages[f"distill_{task}"] = dict(stages[last])
    if settings:
        stages[f"tl_{task}"] = {**stages.get(f"tl_{task}", {}), **settings}
    return replace(config, tasks=tuple(config.tasks) + (task,), methods=("plaid",),
                   stages=stages)


def plan_addition(out: str | Path, task: str, seeds: str | None = None,
                  settings: dict | None = None) -> SkillAddition:
    """Check ``out`` (a finished PLAiD run) and plan ``task`` for ``seeds`` (text such as
    ``0-2``; default: every PLAiD seed there), its transfer stage with ``settings``
    (:func:`new_stage_settings`). Raises ``ValueError`` (``ConfigError`` included) before
    anything is moved or written."""
    out = Path(out)
    backup = out / f"grid-before-{task}.json"
    if not (out / CONFIG).is_file() or not (out / MANIFEST).is_file():
        raise ValueError(f"{out} is not an experiment directory (no experiment.yaml and "
                         f"grid.json)")
    config = load_experiment(out / CONFIG)
    resuming = backup.is_file() and config.tasks[-1] == task
    if resuming:
        config = replace(config, tasks=config.tasks[:-1])
    elif task in config.tasks:
        raise ValueError(f"--task {task!r}: the run has already learned it "
                         f"(tasks {', '.join(config.tasks)})")
    manifest = read_manifest(out, backup.name if resuming else MANIFEST)
    recorded = recorded_seeds(manifest, "plaid")
    if recorded is None:
        raise ValueError(f"{out} has no PLAiD chain to add a skill to")
    chosen = parse_seeds(seeds) if seeds is not None else recorded
    before = {}
    for seed in chosen:
        if seed not in recorded:
            raise ValueError(f"--seeds: {out} has no PLAiD seed {seed}")
        final = final_stage(out, "plaid", seed, manifest)
        result = read_result(final)
        if result is None:
            raise ValueError(f"PLAiD seed {seed} in {out} has not finished ({final.name} "
                             f"has no result); run its experiment to the end first")
        before[seed] = result["scores"]
    grid = build_grid(addition_config(config, task, settings), out, ["plaid"], chosen)
    left = [f"{m} seed {s}" for m, s in recorded_chains(manifest)
            if m != "plaid" or s not in chosen]
    return SkillAddition(out, task, config, grid, tuple(chosen), before, left, resuming)
