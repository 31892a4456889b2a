"""How fast each method learns a new skill: the env steps of the stage that learns it, up to its
first training evaluation at :data:`LEARNED` success on that skill (the paper's Figure 8, and
its claim that MultiTasker needs more samples for each new skill as the skills add up).

    grid = load_grid("results/compare")
    steps_by_seed(grid, "multitasker")   # {0: {"incline": 1433600, "steps": None, ...}, ...}

The stage that learns a skill is the first of its chain whose ``new_task`` it is: PLAiD's and
TL-Only's transfer stage, MultiTasker's RL over every skill so far (its ``success_<task>``
column), Parallel's RL from scratch. None where no training evaluation reached the bar within
the stage's budget, or the stage has not finished. A PLAiD skill also costs its distillation,
whose budget is fixed (the preset's ``distill``); the steps here are those to learn it at all.
"""

from __future__ import annotations

import math

from plaid.experiment.manifest import GridView, StageEntry
from plaid.experiment.measures import expert_stage

LEARNED = 0.9
"""Success on a training evaluation at which a skill counts as learned (the presets' stop
rule asks it of two evaluations in a row)."""


def steps_to_learn(grid: GridView, stage: StageEntry, task: str,
                   bar: float = LEARNED) -> int | None:
    """Env steps of ``stage`` at its first training evaluation with success >= ``bar`` on
    ``task`` (its ``eval.csv``), or None where there is none or the stage has not finished."""
    from plaid.viz.plots import read_csv

    path = grid.out / stage.dir / "eval.csv"
    if grid.result(stage) is None or not path.is_file():
        return None
    rows = read_csv(path)
    column = "success" if len(stage.tasks) == 1 else f"success_{task}"
    for steps, success in zip(rows.get("steps", []), rows.get(column, [])):
        if success >= bar and math.isfinite(steps):  # a blank cell reads as NaN
            return int(steps)
    return None


def steps_by_seed(grid: GridView, method: str) -> dict[int, dict[str, int | None]]:
    """seed -> each skill after the first whose stage of ``method``'s chain has finished ->
    :func:`steps_to_learn` of that stage (None where it did not learn it)."""
    out = {}
    for seed in grid.seeds:
        chain = grid.chain(method, seed)
        stages = {task: expert_stage(chain, task) for task in grid.tasks[1:]}
        out[seed] = {task: steps_to_learn(grid, stage, task) for task, stage in stages.items()
                     if stage is not None and grid.result(stage) is not None}
    return out
