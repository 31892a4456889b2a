"""An experiment's results as data, without checkpoints: ``plaid publish OUT --dest DIR``.

    publish("out/plaid-5seeds", "results/plaid")   # DIR/summary.json, grid.json, stages/*/...
    plaid report results/plaid                     # the report, from that data alone

``DIR`` is an experiment directory that a report can be made from (``grid.json``,
``experiment.yaml``, and per stage its ``result.json``, ``config.yaml`` and logs) with no
checkpoint in it, and ``summary.json``, one record per finished (method, seed) chain:

    {"tasks": [...], "eval_tasks": [...], "methods": {"plaid": {"seeds": {"0": {
        "success": {TASK: x}, "distance": {TASK: m}, "fall_rate": {TASK: x},
        "expert_success": {TASK: x}, "stages": {STAGE: {TASK: {"success": x, "distance": m,
        "fall_rate": x, "score": x}}}, "steps_to_learn": {TASK: N or null}, "env_steps": N,
        "minutes": M, "cpu": "...", "update_dtype": "...", "commit": "...",
        "resumed": false}}}},
     "claims": [{"claim": "...", "measure": "...", "against": METHOD, "differences": {SEED: x},
                 "mean": x, "interval": [low, high], "censored": N, "verdict": "..."}]}

Every number comes from the stages' own ``result.json`` and ``eval.csv``: the final policy's
scores on every evaluation task, each expert's on its own task, every stage's scores where it
was scored, each new skill's env steps to learn it (:mod:`plaid.experiment.learning`), the env
steps and minutes summed over the chain's stages, and the provenance they recorded
(``plaid.provenance``). A chain counts once
all its stages are finished and scored; ``resumed`` is true where any of its stages was
trained over more than one session. ``claims``, where the grid has PLAiD and a method the
paper compares it with, holds the paper's claims as :mod:`plaid.experiment.claims` measures
them. ``DIR`` must be new, or one that ``publish`` wrote before.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from plaid.compat import stage_minutes
from plaid.experiment.claims import paper_claims
from plaid.experiment.learning import steps_by_seed
from plaid.experiment.manifest import (
    CONFIG,
    MANIFEST,
    GridView,
    load_grid,
    read_manifest,
)
from plaid.experiment.measures import expert_stage
from plaid.io import atomic_write_text

SUMMARY = "summary.json"
STAGE_FILES = ("result.json", "config.yaml", "progress.csv", "eval.csv")
"""What a published stage keeps: its result, its training config and its logs (the report's
learning curves); never a checkpoint."""
MEASURES = ("success", "distance", "fall_rate")
STAGE_MEASURES = (*MEASURES, "score")
"""What ``stages`` records of each stage's scoring on each task it was scored on."""


def _one(values: list) -> Any:
    """The one value of ``values`` (None where none is known); several different ones are
    listed, so that a chain run on two CPUs says so."""
    known = sorted({v for v in values if v is not None}, key=str)
    return None if not known else known[0] if len(known) == 1 else known


def chain_record(grid: GridView, method: str, seed: int) -> dict[str, Any] | None:
    """The summary of one (method, seed) chain (see the module's docstring), or None while a
    stage of it has not finished or its final policy misses a score."""
    chain = grid.chain(method, seed)
    results = [grid.result(stage) for stage in chain]
    if any(r is None for r in results):
        return None
    final = results[-1]["scores"]
    if any(task not in final for task in grid.eval_tasks):
        return None
    experts = {}
    for task in grid.tasks:
        stage = expert_stage(chain, task)
        scored = grid.result(stage)["scores"].get(task) if stage is not None else None
        experts[task] = None if scored is None else scored["success"]
    provenance = [r.get("provenance") or {} for r in results]
    return {
        **{m: {task: final[task][m] for task in grid.eval_tasks} for m in MEASURES},
        "expert_success": experts,
        "stages": {stage.name: {task: {m: scored.get(m) for m in STAGE_MEASURES}
                                for task, scored in result.get("scores", {}).items()}
                   for stage, result in zip(chain, results)},
        "steps_to_learn": steps_by_seed(grid, method)[seed],
        "env_steps": int(sum(r["summary"]["steps"] for r in results)),
        "minutes": round(sum(stage_minutes(r) for r in results), 2),
        "cpu": _one([p.get("cpu") for p in provenance]),
        "update_dtype": _one([p.get("update_dtype") for p in provenance]),
        "commit": _one([p.get("commit") for p in provenance]),
        "resumed": any(bool(r.get("resumed")) for r in results),
    }


def results_summary(grid: GridView, methods: list[str] | None = None) -> dict[str, Any]:
    """``summary.json``'s content for ``methods`` (default: every method of the grid)."""
    out: dict[str, Any] = {"tasks": list(grid.tasks), "eval_tasks": list(grid.eval_tasks),
                           "methods": {}}
    for method in methods or grid.methods:
        seeds = {}
        for seed in grid.seeds:
            record = chain_record(grid, method, seed) if seed in grid.chains.get(method, {}) \
                else None
            if record is not None:
                seeds[str(seed)] = record
        out["methods"][method] = {"seeds": seeds}
    claims = paper_claims(grid)
    if claims:
        out["claims"] = [claim.record() for claim in claims]
    return out


def _check_dest(dest: Path, source: Path) -> None:
    """``dest`` is new (or empty), or a folder that ``publish`` wrote, and not ``source``."""
    if dest.resolve() == source.resolve() or source.resolve() in dest.resolve().parents:
        raise ValueError(f"--dest {dest} is inside the experiment {source}; publish elsewhere")
    if dest.exists() and not dest.is_dir():
        raise ValueError(f"--dest {dest} is a file, not a folder")
    if dest.is_dir() and any(dest.iterdir()) and not (dest / SUMMARY).is_file():
        raise ValueError(f"--dest {dest} holds files that publish did not write (no "
                         f"{SUMMARY}); give a new folder")


def _inside(root: Path, relative: str) -> Path:
    """``root / relative``, which must stay inside ``root`` (a crafted ``grid.json`` must not
    make publish read or write elsewhere)."""
    path = (root / relative).resolve()
    if root.resolve() not in path.parents:
        raise ValueError(f"{root / MANIFEST}: stage directory {relative!r} is outside "
                         f"the experiment")
    return path


def _copy(source: Path, target: Path) -> None:
    """``source`` to ``target``, atomically: a reader never sees half a file."""
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(f".{target.name}.tmp")
    shutil.copyfile(source, temporary)
    temporary.replace(target)


def publish(out: str | Path, dest: str | Path, methods: list[str] | None = None) -> Path:
    """Write the results of experiment ``out`` into ``dest`` (see the module's docstring);
    returns the path of ``summary.json``. A stage directory outside ``out``, or a ``dest``
    with files that publish did not write, is a ValueError."""
    out, dest = Path(out), Path(dest)
    grid = load_grid(out)
    _check_dest(dest, out)
    summary = results_summary(grid, methods)
    manifest = read_manifest(out)
    kept = {m: manifest["chains"][m] for m in summary["methods"]}
    for chains in kept.values():
        for entries in chains.values():
            for entry in entries:
                stage = _inside(out, entry["dir"])
                for name in STAGE_FILES:
                    if (stage / name).is_file():
                        _copy(stage / name, dest / entry["dir"] / name)
    if (out / CONFIG).is_file():
        _copy(out / CONFIG, dest / CONFIG)
    atomic_write_text(dest / MANIFEST, json.dumps(
        {**manifest, "methods": list(kept), "chains": kept}, indent=1) + "\n")
    return atomic_write_text(dest / SUMMARY, json.dumps(summary, indent=1, allow_nan=False)
                             + "\n")
