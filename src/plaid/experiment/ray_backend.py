"""The grid on a Ray cluster: every stage a Ray task, chained by the grid's own scheduler.

    backend = RayBackend(evaluation, address="auto", cpus_per_stage=2, retries=2)
    run_grid(grid, backend=backend)   # plaid.experiment.scheduler

The stages are the local backend's units, unchanged: a stage is submitted as a task that asks
for ``cpus_per_stage`` CPUs once every stage it starts from has finished, and independent chains
run side by side as far as the cluster's CPUs allow. Every node must reach the experiment
directory at the same path (shared storage); a stage writes there atomically, so a rerun of the
same command skips finished stages exactly as the local backend does.

``workers`` caps the stages that run at once below what the CPUs allow (``plaid experiment
--workers``). A stop (Ctrl-C, SIGTERM) stops the stages as the local pool does: each at the end
of its update, with a checkpoint, and the grid waits until they have.

Faults: when the worker running a stage dies (its process is killed, its node goes away), Ray
runs the task again, up to ``retries`` times, and the stage resumes from its last checkpoint. A
stage that raises, or whose retries are spent, is reported with its error; the stages that need
it are skipped and the rest of the grid goes on.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

from plaid.experiment.config import StageEval
from plaid.experiment.backends import Backend, run_job
from plaid.experiment.plan import StageJob
from plaid.experiment.worker_terrains import check_sendable, job_terrains

INSTALL_HINT = "the ray backend needs Ray: pip install 'plaid[ray]' (or pip install ray)"

FORWARDED_ENV = ("PLAID_FAULT_EXIT", "MUJOCO_GL")
"""Environment variables handed to the workers of a local Ray instance."""


def import_ray():
    try:
        import ray
    except ImportError:
        raise RuntimeError(INSTALL_HINT) from None
    return ray


def _stage_task(job: StageJob, evaluation: StageEval, threads: int, terrains=()) -> dict:
    return run_job(job, evaluation, threads, False, terrains)


class RayBackend(Backend):
    """Stages as Ray tasks on a cluster (``address``) or on a local Ray instance.

    Every stage is scored by the task that trained it, whatever ``evaluation.score_at`` says:
    ``end`` would score the whole grid in the driver, which may be a small head node, one
    stage after another, where the workers score theirs side by side. The numbers are the
    same either way."""

    def __init__(self, evaluation: StageEval, address: str | None = None,
                 cpus_per_stage: int = 1, retries: int = 2, num_cpus: int | None = None,
                 workers: int | None = None):
        if cpus_per_stage < 1:
            raise ValueError(f"cpus_per_stage must be >= 1, got {cpus_per_stage}")
        if workers is not None and workers < 1:
            raise ValueError(f"--workers must be >= 1, got {workers}")
        if retries < 0:
            raise ValueError(f"retries must be >= 0, got {retries}")
        ray = import_ray()
        self.ray = ray
        self.evaluation = dataclasses.replace(evaluation, score_at="stage")
        self.cpus_per_stage = self.cores_per_stage = cpus_per_stage
        self.retries = retries
        self.started_here = not ray.is_initialized()
        if self.started_here:
            env = {k: os.environ[k] for k in FORWARDED_ENV if k in os.environ}
            options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                       "configure_logging": False}
            if address:
                options["address"] = address
            else:  # a local instance sized to this machine
                options["num_cpus"] = num_cpus or os.cpu_count() or 1
            if env:
                options["runtime_env"] = {"env_vars": env}
            ray.init(**options)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        if cpus < cpus_per_stage:
            raise ValueError(f"cpus_per_stage is {cpus_per_stage} but the Ray cluster has "
                             f"{cpus} CPUs")
        self.cpus = cpus
        self.slots = max(1, cpus // cpus_per_stage)
        if workers is not None:
            self.slots = min(self.slots, workers)
        self.remote = ray.remote(num_cpus=cpus_per_stage, max_retries=retries,
                                 retry_exceptions=False)(_stage_task)
        self.running: dict[Any, StageJob] = {}

    def describe(self) -> str:
        return (f"Ray: {self.slots} stage(s) at a time, {self.cpus_per_stage} CPUs each, on "
                f"{self.cpus} CPUs, {self.retries} retries per stage")

    def check(self, jobs: list[StageJob]) -> None:
        from ray import cloudpickle

        check_sendable(jobs, cloudpickle.dumps, "the Ray workers")

    def submit(self, job: StageJob) -> None:
        ref = self.remote.remote(job, self.evaluation, self.cpus_per_stage, job_terrains(job))
        self.running[ref] = job

    def wait(self):
        done, _ = self.ray.wait(list(self.running), num_returns=1)
        out = []
        for ref in done:
            job = self.running.pop(ref)
            try:
                out.append((job, self.ray.get(ref), None))
            except self.ray.exceptions.RayError as err:
                out.append((job, None, f"{type(err).__name__}: {err}"))
        return out

    def close(self, interrupted: bool = False) -> None:
        """Stop the stages still running and wait until they have. A cancel without force
        raises ``KeyboardInterrupt`` in its task through SIGINT's handler, which in training
        is the trainer's: the stage stops at the end of its update and writes its checkpoint
        (a stage waiting for CPUs never starts). A second signal meanwhile ends them at once,
        saving nothing, as it ends a training."""
        running = list(self.running)
        for ref in running:
            self.ray.cancel(ref)
        try:
            if running:
                self.ray.wait(running, num_returns=len(running))
        except KeyboardInterrupt:
            for ref in running:
                self.ray.cancel(ref, force=True)
            raise
        finally:
            self.running.clear()
            if self.started_here:
                self.ray.shutdown()
