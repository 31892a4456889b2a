"""Where the grid's stages run on this machine: in this process, or in a pool of worker
processes; :mod:`plaid.experiment.ray_backend` runs them on a Ray cluster.

The scheduler (:func:`plaid.experiment.scheduler.run_grid`) hands a backend every stage whose
inputs are done, up to its ``slots`` at once. With one worker the stages run in this process,
one after another on every core, with a progress bar; with more, each stage runs in its own
process (started with spawn) on an equal share of the cores. Every backend runs a stage with
:func:`run_job`.
"""

from __future__ import annotations

import multiprocessing
import os
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

from plaid.experiment.config import StageEval
from plaid.experiment.grid import Grid
from plaid.experiment.plan import StageJob
from plaid.experiment.stage import run_stage
from plaid.runtime import SignalGuard
from plaid.experiment.worker_terrains import (check_sendable, job_terrains, register,
                                              spawn_dumps)


def run_job(job: StageJob, evaluation: StageEval, threads: int, progress: bool,
             terrains=()) -> dict:
    """Run ``job`` (:func:`plaid.experiment.stage.run_stage`) on ``threads`` cores: the unit
    of work of every backend. In a worker process, ``terrains`` are the registrations it was
    sent (:mod:`plaid.experiment.worker_terrains`), made first."""
    register(terrains)
    return run_stage(job, evaluation, progress=progress, torch_threads=threads,
                     physics_threads=threads)


class Backend:
    """Where stages run. The grid hands a backend every stage whose inputs are done, up to
    ``slots`` at once, and takes back each stage's result (or error) as it finishes."""

    slots: int = 1
    cores_per_stage: int = 1
    evaluation: StageEval
    """How the backend's stages are scored: with ``score_at: end`` they leave it to the grid,
    which scores them after the last, in one pass in its own process; with ``stage`` each
    stage scores itself as it ends, with the same numbers."""

    @property
    def score_at_end(self) -> bool:
        return self.evaluation.score_at == "end"

    def describe(self) -> str:
        raise NotImplementedError

    def check(self, jobs: list[StageJob]) -> None:
        """Before any stage runs: raise ``ConfigError`` for a stage of ``jobs`` that this
        backend's workers could not run (a terrain registered here they cannot receive)."""

    def submit(self, job: StageJob) -> None:
        raise NotImplementedError

    def wait(self) -> list[tuple[StageJob, dict | None, str | None]]:
        """Block until at least one submitted stage ends: ``(job, result, None)`` for a stage
        that finished, ``(job, None, error text)`` for one that failed."""
        raise NotImplementedError

    def close(self, interrupted: bool = False) -> None:
        """Release the backend; ``interrupted`` (Ctrl-C, SIGTERM) asks the stages still
        running to stop, each at the end of its update with a checkpoint."""


class InProcess(Backend):
    """One stage at a time in this process, on every core, with a progress bar."""

    def __init__(self, evaluation: StageEval, progress: bool = True):
        self.evaluation, self.progress = evaluation, progress
        self.cores_per_stage = os.cpu_count() or 1
        self.queue: list[StageJob] = []

    def describe(self) -> str:
        return f"one stage at a time on {self.cores_per_stage} cores"

    def submit(self, job: StageJob) -> None:
        self.queue.append(job)

    def wait(self):
        job = self.queue.pop(0)
        try:
            result = run_job(job, self.evaluation, self.cores_per_stage, self.progress)
        except Exception:  # noqa: BLE001 - reported, and the grid goes on
            return [(job, None, traceback.format_exc())]
        return [(job, result, None)]


_JOB_RUNNING = False
"""In a pool worker: whether it is running a stage (:func:`_pool_job`)."""


def _worker_start(parent: int) -> None:
    """A pool worker's set-up. It leaves the terminal's process group, so that a Ctrl-C reaches
    its stage once, through the grid, which passes one SIGINT to each worker (a second would
    stop a training at once, not at the end of its update). SIGINT stops the stage: training
    installs its own handler (at the end of the update, with a checkpoint), and before or
    after training (loading, scoring) it raises ``KeyboardInterrupt``; an idle worker ignores
    it. A worker whose grid died stops its stage the same way and exits once it has."""
    import signal
    import threading

    os.setpgrp()

    SignalGuard((signal.SIGINT,), defer=0, active=lambda: _JOB_RUNNING).install()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGINT)
        while _JOB_RUNNING:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="plaid-grid-watch").start()


def _pool_job(job: StageJob, evaluation: StageEval, threads: int, terrains=()) -> dict:
    """:func:`run_job` in a pool worker, marked as running for the worker's SIGINT."""
    global _JOB_RUNNING
    _JOB_RUNNING = True
    try:
        return run_job(job, evaluation, threads, False, terrains)
    finally:
        _JOB_RUNNING = False


class _TrackedContext:
    """The spawn context of :mod:`multiprocessing`, keeping every process it makes: the pool's
    workers, which a stop signals and waits for (the executor does not list them)."""

    def __init__(self):
        self._context = multiprocessing.get_context("spawn")
        self.processes: list = []

    def Process(self, *args, **kwargs):  # noqa: N802 - the context's own name
        process = self._context.Process(*args, **kwargs)
        self.processes.append(process)
        return process

    def __getattr__(self, name: str):
        return getattr(self._context, name)


class ProcessPool(Backend):
    """``workers`` stages at once, each its own process with an equal share of the cores."""

    def __init__(self, evaluation: StageEval, workers: int):
        self.evaluation, self.slots = evaluation, workers
        self.cores = os.cpu_count() or 1
        self.cores_per_stage = max(1, self.cores // workers)
        self.context = _TrackedContext()
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=self.context,
                                        initializer=_worker_start, initargs=(os.getpid(),))
        self.running: dict[Future, StageJob] = {}

    def describe(self) -> str:
        return f"{self.slots} stages at a time on {self.cores} cores"

    def check(self, jobs: list[StageJob]) -> None:
        check_sendable(jobs, spawn_dumps, "the pool's worker processes")

    def submit(self, job: StageJob) -> None:
        future = self.pool.submit(_pool_job, job, self.evaluation, self.cores_per_stage,
                                  job_terrains(job))
        self.running[future] = job

    def wait(self):
        done, _ = wait(self.running, return_when=FIRST_COMPLETED)
        out = []
        for future in done:
            job = self.running.pop(future)
            try:
                out.append((job, future.result(), None))
            except Exception:  # noqa: BLE001 - reported, and the grid goes on
                out.append((job, None, traceback.format_exc()))
        return out

    def close(self, interrupted: bool = False) -> None:
        processes = [p for p in self.context.processes if p.pid is not None]  # started
        self.pool.shutdown(wait=False, cancel_futures=True)  # no new stage starts
        if interrupted:
            import signal

            for process in processes:
                if process.is_alive():
                    os.kill(process.pid, signal.SIGINT)
        for process in processes:  # each stage stopped, its checkpoint written
            process.join()
        self.pool.shutdown(wait=True)


def local_backend(grid: Grid, workers: int | None = None, progress: bool = True) -> Backend:
    """This machine's backend for ``grid`` with ``workers`` (default: the config's)."""
    workers = max(1, int(workers or grid.config.workers))
    if workers == 1:
        return InProcess(grid.config.evaluation, progress)
    return ProcessPool(grid.config.evaluation, workers)
