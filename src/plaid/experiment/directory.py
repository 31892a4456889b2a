"""What a run does with an experiment directory that already holds an experiment.

A directory holds one experiment: its ``experiment.yaml`` and the chains in its ``grid.json``.
Before any work, :func:`check_directory` compares the config of a new run with the one there:
the same experiment (its config differs only in what does not change a stage's numbers, such as
thread counts, or in what runs: methods, seeds, workers) runs into it; another one is refused
unless the run says what to do with the old chains (:data:`MERGE_MODES`).
"""

from __future__ import annotations

from plaid.config import ConfigError, differences, to_dict
from plaid.experiment.grid import Grid
from plaid.experiment.manifest import (
    CONFIG,
    check_same_tasks,
    read_manifest,
    recorded_chain,
)
from plaid.outputs import is_run_dir
from plaid.train.config import RUNTIME_FIELDS

MERGE_MODES = ("new", "extend", "replace")
"""What a run does with an experiment directory that already holds another config: ``new``
refuses (the default), ``extend`` keeps the old chains beside the new ones, ``replace`` keeps
only the new ones (the stage directories no chain uses any more are listed, never deleted)."""

SAME_EXPERIMENT_FIELDS = ("methods", "seeds", "workers", "cluster")
"""Config fields that choose what runs, or how, not what a stage computes: an experiment may be
run again with others and stays the same experiment."""

SAME_RESULT_FIELDS = ("evaluation.score_at",)
"""Fields that choose when the same numbers are made (each stage as it ends, or all at the
end); with the training's ``RUNTIME_FIELDS`` (threads, checkpoint timing) anywhere in the
config, they leave it the same experiment."""


def config_changes(grid: Grid) -> list[str]:
    """The fields (dotted) where ``grid``'s config differs from the one its directory already
    holds, beside those that do not change the experiment; empty for a new directory."""
    from plaid.experiment.config import load_experiment

    path = grid.out / CONFIG
    if not path.is_file():
        return []
    old = to_dict(load_experiment(path))
    return [k for k in differences(old, to_dict(grid.config))
            if k.split(".")[0] not in SAME_EXPERIMENT_FIELDS
            and k.split(".")[-1] not in RUNTIME_FIELDS and k not in SAME_RESULT_FIELDS]


def orphaned_stages(grid: Grid) -> list[str]:
    """Stage directories under ``grid.out/stages`` that none of ``grid``'s chains uses."""
    stages = grid.out / "stages"
    if not stages.is_dir():
        return []
    used = {job.dir.name for job in grid.jobs}
    return sorted(p.name for p in stages.iterdir() if p.is_dir() and p.name not in used)


def check_directory(grid: Grid, mode: str = "new") -> list[str]:
    """Before any work: refuse to write into a directory that holds a different experiment,
    unless ``mode`` says what to do with it (:data:`MERGE_MODES`). Returns the stages that
    ``replace`` leaves unused (empty otherwise)."""
    if mode not in MERGE_MODES:
        raise ConfigError(f"mode {mode!r} is not one of {', '.join(MERGE_MODES)}")
    if is_run_dir(grid.out) and not (grid.out / CONFIG).is_file():
        raise ConfigError(f"{grid.out} holds a training run (its config.yaml), not an "
                          f"experiment; give an experiment another --out")
    changes = config_changes(grid)
    if changes and mode == "new":
        shown = ", ".join(changes[:8]) + (f" and {len(changes) - 8} more" if len(changes) > 8
                                          else "")
        raise ConfigError(f"{grid.out} holds an experiment with another config ({shown} "
                          f"{'differs' if len(changes) == 1 else 'differ'}); "
                          f"{_dtype_hint(grid, changes)}--extend adds "
                          f"this one's chains beside its own, --replace makes this config the "
                          f"experiment's, or use another --out")
    if changes and mode == "extend":
        _check_extension(grid)
    return orphaned_stages(grid) if mode == "replace" else []


def _dtype_hint(grid: Grid, changes: list[str]) -> str:
    """What to do when the experiment differs in an ``update_dtype``: ``auto`` means another
    dtype on this CPU than on the one the directory's stages ran on."""
    fields = [k for k in changes if k.rsplit(".", 1)[-1] == "update_dtype"]
    if not fields:
        return ""
    return (f"its stages ran with the {fields[0]} recorded in {grid.out / CONFIG}, which "
            f"'auto' does not mean on this CPU: set it so in the config to continue them here "
            f"(slow where that dtype is emulated), or ")


def _check_extension(grid: Grid) -> None:
    """``--extend`` adds chains beside the directory's: over the same tasks, and none of them a
    (method, seed) the directory already holds with other stages (that would put two configs'
    results in one row of the report)."""
    old = read_manifest(grid.out)
    if old is None:
        return
    check_same_tasks(old, grid.out, grid.config.tasks)
    clash = [f"{method} seed {seed}" for method in grid.methods for seed in grid.seeds
             if recorded_chain(old, method, seed) not in (
                 None, [j.describe() for j in grid.chains[method][seed]])]
    if clash:
        raise ConfigError(f"--extend adds chains beside {grid.out}'s own, and it already holds "
                          f"{', '.join(clash)} with another config; choose other --methods or "
                          f"--seeds, --replace to make this config the experiment's, or use "
                          f"another --out")
