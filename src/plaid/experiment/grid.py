"""The experiment grid: methods x seeds, every chain a sequence of resumable stages.

    grid = build_grid(load_experiment("plaid"), "out/grid", methods=["plaid", "tl-only"],
                      seeds=[0, 1])
    outcome = run_grid(grid, workers=2)   # plaid.experiment.scheduler

``out/`` holds ``experiment.yaml`` (the config), ``grid.json`` (each chain's stages and their
directories, read by the report) and ``stages/`` (one directory per distinct stage, shared by the
chains that contain it). Run the same command again after a kill and finished stages are
skipped, the interrupted one resumes from its last checkpoint, and the rest run.

This module is the grid itself: its chains, and its distinct stages in an order that runs each
after the stages it needs. The rest of the experiment runner has a module each:

* :mod:`plaid.experiment.directory`: what a run may do with a directory that already holds an
  experiment (``--extend``, ``--replace``);
* :mod:`plaid.experiment.manifest`: ``experiment.yaml`` and ``grid.json``, written and read;
* :mod:`plaid.experiment.scheduler`: :func:`~plaid.experiment.scheduler.run_grid`, which hands
  the stages whose inputs are done to a backend and reports progress;
* :mod:`plaid.experiment.backends` (this machine: in this process, or a pool of worker
  processes) and :mod:`plaid.experiment.ray_backend` (a Ray cluster): where stages run.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from plaid.config import ConfigError
from plaid.experiment.config import ExperimentConfig, check_methods
from plaid.experiment.plan import StageJob, chain_jobs, check_stage_names, resolved_experiment


@dataclass
class Grid:
    """The chains of ``methods`` x ``seeds`` of one experiment, planned into ``out`` (see
    :func:`build_grid`)."""

    config: ExperimentConfig
    out: Path
    methods: tuple[str, ...]
    seeds: tuple[int, ...]
    chains: dict[str, dict[int, list[StageJob]]]

    @functools.cached_property
    def users(self) -> dict[Path, list[str]]:
        """The methods whose chains contain each stage."""
        users: dict[Path, list[str]] = {}
        for method in self.methods:
            for seed in self.seeds:
                for job in self.chains[method][seed]:
                    if method not in users.setdefault(job.dir, []):
                        users[job.dir].append(method)
        return users

    def label(self, job: StageJob) -> str:
        return f"{job.stage.name} seed {job.seed} ({', '.join(self.users[job.dir])})"

    @property
    def jobs(self) -> list[StageJob]:
        """Every distinct stage once, each after the stages it depends on."""
        unique: dict[Path, StageJob] = {}
        for seed in self.seeds:
            for method in self.methods:
                for job in self.chains[method][seed]:  # final in one chain: final
                    if job.final or job.dir not in unique:
                        unique[job.dir] = job
        return list(unique.values())


def build_grid(config: ExperimentConfig, out: str | Path, methods=None, seeds=None) -> Grid:
    """Plan every chain; raises ``ConfigError`` for a bad method, stage name or override before
    any work starts. ``update_dtype: auto`` is planned as this CPU's dtype
    (:func:`plaid.experiment.plan.resolved_experiment`), in the grid's config too."""
    methods = check_methods(methods if methods is not None else config.methods)
    seeds = tuple(int(s) for s in (seeds if seeds is not None else config.seeds))
    if not seeds:
        raise ConfigError("--seeds must name at least one seed")
    # a stage override names a stage of the config's methods or of those chosen: a preset's
    # overrides of the methods not chosen (--methods tl-only of compare) are not typos
    check_stage_names(config, tuple(dict.fromkeys(tuple(config.methods) + methods)))
    config = resolved_experiment(config)  # the directory records the dtype its stages use
    out = Path(out)
    chains = {m: {s: chain_jobs(m, s, config, out) for s in seeds} for m in methods}
    for job in {j.dir: j for c in chains.values() for jobs in c.values() for j in jobs}.values():
        try:  # a stage that would learn nothing, refused before any stage runs
            job.config.check_budget()
        except ValueError as err:
            raise ConfigError(f"stage {job.stage.name}: {err}") from None
    return Grid(config, out, methods, seeds, chains)
