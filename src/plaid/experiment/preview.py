"""What a run of a grid would do, stage by stage, without doing any of it.

``plaid experiment CONFIG --out DIR --plan`` prints :func:`plan_lines`, one JSON line per
(method, seed, stage) of every chain, a stage shared by several chains once in each:

    {"method": "plaid", "seed": 0, "stage": "tl_incline", "key": "3f0c...", "state": "resume",
     "steps": 819200, "depends": ["rl_flat"]}

``state`` is what the run would do with the stage's directory (:func:`stage_state`); ``steps``
is its budget (its training config's ``total_steps``); ``depends`` names the stages of the
chain it starts from or learns from. It reads the directory and writes nothing.
"""

from __future__ import annotations

from plaid.experiment.config import StageEval
from plaid.experiment.grid import Grid
from plaid.experiment.plan import StageJob
from plaid.experiment.stage import job_missing_scores, read_result

STATES = ("done", "resume", "run", "reuse")
"""``done``: finished, with every score it needs (skipped); ``resume``: stopped part-way, with a
checkpoint to continue from; ``run``: anything else (trained from the start, or a finished
stage whose scores are missing or were made with other settings, scored again); ``reuse``:
finished in the experiment of ``--reuse`` (:mod:`plaid.experiment.reuse`), taken from there."""


def stage_state(job: StageJob, evaluation: StageEval) -> str:
    """One of :data:`STATES` for ``job``'s directory under ``evaluation``."""
    result = read_result(job.dir)
    if result is not None:
        return "run" if job_missing_scores(job, result, evaluation) else "done"
    return "resume" if (job.dir / "checkpoints" / "latest.pt").is_file() else "run"


def plan_lines(grid: Grid, reused: frozenset[str] = frozenset()) -> list[dict]:
    """Every chain's stages in training order, methods then seeds as the grid lists them; the
    stage directories named in ``reused`` are ``reuse``."""
    evaluation = grid.config.evaluation
    runs = {job.dir: job for job in grid.jobs}  # the one job a shared stage runs as
    lines = []
    for method in grid.methods:
        for seed in grid.seeds:
            chain = grid.chains[method][seed]
            names = {job.dir: job.stage.name for job in chain}
            for job in chain:
                lines.append({"method": method, "seed": seed, "stage": job.stage.name,
                              "key": job.key,
                              "state": "reuse" if job.dir.name in reused
                              else stage_state(runs[job.dir], evaluation),
                              "steps": job.config.total_steps,
                              "depends": [names[d] for d in job.depends]})
    return lines
