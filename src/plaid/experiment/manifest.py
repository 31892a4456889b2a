"""An experiment directory's ``grid.json`` and ``experiment.yaml``: the one module that writes
and reads ``grid.json``.

    write_manifest(grid)                 # experiment.yaml and grid.json of a planned grid
    grid = load_grid("out/experiment")   # grid.json and every finished stage's result.json
    grid.chain("plaid", 0)[-1]           # the final stage of PLAiD seed 0: a StageEntry
    grid.result(stage)                   # its result.json, or None while it has not finished

``grid.json`` records each chain's stages (each entry a
:meth:`plaid.experiment.plan.StageJob.describe`). The report reads it as a :class:`GridView` of
:class:`StageEntry` chains. These differ from the types that plan and run the grid,
:class:`plaid.experiment.plan.Stage` and :class:`plaid.experiment.grid.Grid`, on purpose: those
hold the experiment's config and every stage's training config, while a ``grid.json`` holds
only what the report needs (each stage's name, role, tasks, new task and directory), so that a
report can be made from an experiment directory alone, without its config and without planning
anything. The runner reads the file as it was written (:func:`read_manifest`), to compare it
with a new run's chains and to find a chain's final stage.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from plaid.compat import upgrade_manifest_stage
from plaid.config import ConfigError, dump_yaml, to_dict
from plaid.experiment.config import METHODS
from plaid.experiment.validate import (
    check_result,
    config_tasks,
    known_tasks,
    read_json,
    stage_dir,
)
from plaid.io import atomic_write_text

if TYPE_CHECKING:
    from plaid.experiment.grid import Grid

MANIFEST = "grid.json"
CONFIG = "experiment.yaml"

ROLES = ("rl", "tl", "multitask", "distill")
"""What a stage's ``role`` may be (``plaid.experiment.plan.Stage.role``)."""
"""The roles of stage that :func:`plaid.experiment.plan.plan` makes: from scratch, transfer
learning, one RL run over several tasks, DAgger."""


@dataclass(frozen=True)
class StageEntry:
    """One stage of a chain as ``grid.json`` records it: a training run in ``OUT/<dir>``."""
    name: str
    role: str
    tasks: tuple[str, ...]
    new_task: str | None
    dir: str


@dataclass
class GridView:
    """An experiment directory as read by :func:`load_grid`: its ``grid.json`` and the
    ``result.json`` of every finished stage."""
    out: Path
    tasks: list[str]
    """The curriculum, in order."""
    eval_tasks: list[str]
    """The tasks every stage's policy is scored on (the curriculum's and zero-shot ones)."""
    methods: list[str]
    seeds: list[int]
    chains: dict[str, dict[int, list[StageEntry]]]
    """method -> seed -> its stages, in training order."""
    results: dict[str, dict[str, Any]]
    """stage dir -> its ``result.json``, for the stages that have finished."""

    def result(self, stage: StageEntry) -> dict[str, Any] | None:
        """The stage's ``result.json``, or None while it has not finished."""
        return self.results.get(stage.dir)

    def chain(self, method: str, seed: int) -> list[StageEntry]:
        """The (method, seed)'s stages; a clear error for a method the grid does not have."""
        if method not in self.chains:
            raise ValueError(f"{self.out}: no method {method!r} in the grid "
                             f"(it has {', '.join(self.methods)})")
        return self.chains[method][seed]


def _read_json(path: Path) -> Any:
    return read_json(path)


def _require(mapping: Any, key: str, types: type | tuple[type, ...], where: str) -> Any:
    """``mapping[key]``, which must be one of ``types``; else a ValueError that says where."""
    if not isinstance(mapping, dict) or key not in mapping:
        raise ValueError(f"{where}: missing {key!r}")
    if not isinstance(mapping[key], types):
        names = " or ".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
        raise ValueError(f"{where}: {key!r} must be a {names}, got {mapping[key]!r}")
    return mapping[key]


def _parse_stage(entry: Any, where: str, out: Path, own: frozenset[str]) -> StageEntry:
    entry = upgrade_manifest_stage(entry)
    new_task = _require(entry, "new_task", (str, type(None)), where)
    stage = StageEntry(name=_require(entry, "name", str, where),
                       role=_require(entry, "role", str, where),
                       tasks=tuple(known_tasks(_require(entry, "tasks", list, where), where,
                                               own)),
                       new_task=new_task and known_tasks([new_task], where, own)[0],
                       dir=stage_dir(out, _require(entry, "dir", str, where), where))
    if stage.role not in ROLES:
        raise ValueError(f"{where}: unknown stage role {stage.role!r} (one of {', '.join(ROLES)})")
    return stage


def _parse_chains(raw: Any, methods: list[str], seeds: list[int], where: str, out: Path,
                  own: frozenset[str]) -> dict[str, dict[int, list[StageEntry]]]:
    chains: dict[str, dict[int, list[StageEntry]]] = {}
    for method in methods:
        per_seed = _require(raw, method, dict, f"{where} chains")
        chains[method] = {}
        for seed in seeds:
            entries = _require(per_seed, str(seed), list, f"{where} chains[{method!r}]")
            if not entries:
                raise ValueError(f"{where}: the chain of {method!r}, seed {seed} is empty")
            chains[method][seed] = [
                _parse_stage(e, f"{where} chains[{method!r}][{seed!r}][{i}]", out, own)
                for i, e in enumerate(entries)]
    return chains


def load_grid(out: str | os.PathLike) -> GridView:
    """Read ``OUT/grid.json`` and the ``result.json`` of every finished stage.

    A missing or malformed ``grid.json`` (or an unreadable ``result.json``) is a ValueError
    that names the file."""
    out = Path(out)
    path = out / MANIFEST
    raw = read_manifest(out)
    if raw is None:
        raise ValueError(f"{path}: not found; is {out} an experiment directory?")
    where = str(path)
    lists = {key: _require(raw, key, list, where)
             for key in ("tasks", "eval_tasks", "methods", "seeds")}
    for key, values in lists.items():
        if not values:
            raise ValueError(f"{where}: {key!r} is empty")
    if not all(isinstance(s, int) and not isinstance(s, bool) for s in lists["seeds"]):
        raise ValueError(f"{where}: seeds must be integers, got {lists['seeds']!r}")
    own = config_tasks(out)
    for key in ("tasks", "eval_tasks"):
        known_tasks(lists[key], f"{where} {key}", own)
    own = frozenset(lists["tasks"] + lists["eval_tasks"])  # what stages and results may name
    unknown = [m for m in lists["methods"] if m not in METHODS]
    if unknown:
        raise ValueError(f"{where}: unknown methods {unknown} (plaid's are "
                         f"{', '.join(METHODS)})")
    chains = _parse_chains(_require(raw, "chains", dict, where), lists["methods"],
                           lists["seeds"], where, out, own)
    dirs = {s.dir for per_seed in chains.values() for chain in per_seed.values() for s in chain}
    results = {d: check_result(_read_json(out / d / "result.json"),
                               str(out / d / "result.json"), own)
               for d in sorted(dirs) if (out / d / "result.json").is_file()}
    return GridView(out=out, tasks=lists["tasks"], eval_tasks=lists["eval_tasks"],
                methods=lists["methods"], seeds=lists["seeds"], chains=chains, results=results)


def read_manifest(out: str | os.PathLike, name: str = MANIFEST) -> dict | None:
    """``OUT/grid.json`` (or ``name``, a copy of it) as written, or None where there is none;
    malformed JSON is a ValueError that names the file."""
    path = Path(out) / name
    return _read_json(path) if path.is_file() else None


def check_same_tasks(manifest: dict, out: Path, tasks) -> None:
    """Chains are only added beside those of ``manifest`` (``out``'s) over the same tasks."""
    if manifest["tasks"] != list(tasks):
        raise ConfigError(f"{out} holds an experiment over the tasks {manifest['tasks']}, "
                          f"not {list(tasks)}; use another --out")


def recorded_chain(manifest: dict, method: str, seed: int) -> list[dict] | None:
    """The entries ``manifest`` holds for the chain of (``method``, ``seed``), or None."""
    return manifest["chains"].get(method, {}).get(str(seed))


def recorded_seeds(manifest: dict, method: str) -> tuple[int, ...] | None:
    """The seeds of ``method``'s chains in ``manifest``, or None without any."""
    chains = manifest["chains"].get(method)
    return None if chains is None else tuple(int(s) for s in chains)


def recorded_chains(manifest: dict) -> list[tuple[str, int]]:
    """Every (method, seed) chain ``manifest`` holds, in its order."""
    return [(m, int(s)) for m, chains in manifest["chains"].items() for s in chains]


def final_stage(out: Path, method: str, seed: int, manifest: dict | None = None) -> Path:
    """The directory of a chain's last stage, from ``manifest`` (default: ``out``'s)."""
    manifest = manifest or read_manifest(out)
    return Path(out) / recorded_chain(manifest, method, seed)[-1]["dir"]


def write_manifest(grid: Grid, mode: str = "extend") -> Path:
    """``experiment.yaml`` and ``grid.json``; with ``mode`` extend, the chains of an earlier
    grid in the same directory (over the same tasks) are kept beside this one's."""
    path = grid.out / MANIFEST
    chains: dict[str, dict[str, list]] = {}
    methods: list[str] = []
    seeds: list[int] = []
    old = read_manifest(grid.out)
    if old is not None and mode == "extend":
        check_same_tasks(old, grid.out, grid.config.tasks)
        chains, methods, seeds = old["chains"], old["methods"], old["seeds"]
    for method in grid.methods:
        for seed in grid.seeds:
            chains.setdefault(method, {})[str(seed)] = [
                j.describe() for j in grid.chains[method][seed]]
    methods = list(dict.fromkeys(list(methods) + list(grid.methods)))
    seeds = sorted(set(seeds) | set(grid.seeds))
    manifest = {"tasks": list(grid.config.tasks), "eval_tasks": list(grid.config.eval_tasks),
                "methods": methods, "seeds": seeds, "chains": chains}
    grid.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(grid.out / CONFIG, dump_yaml(to_dict(grid.config)))
    return atomic_write_text(path, json.dumps(manifest, indent=1) + "\n")


def set_aside(out: Path, name: str) -> Path:
    """Keep ``out``'s ``grid.json`` as ``name`` beside it and remove it (``plaid add-skill``,
    which makes a new grid in the same directory); returns the copy's path."""
    copy = Path(out) / name
    shutil.copyfile(Path(out) / MANIFEST, copy)
    (Path(out) / MANIFEST).unlink()
    return copy
