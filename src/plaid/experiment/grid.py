"""The experiment grid: methods x seeds, every chain a sequence of resumable stages.

    grid = build_grid(load_experiment("plaid"), "out/grid", methods=["plaid", "tl-only"],
                      seeds=[0, 1])
    outcome = run_grid(grid, workers=2)

``out/`` holds ``experiment.yaml`` (the config), ``grid.json`` (each chain's stages and their
directories, read by the report) and ``stages/`` (one directory per distinct stage, shared by the
chains that contain it). Run the same command again after a kill and finished stages are
skipped, the interrupted one resumes from its last checkpoint, and the rest run.

The local backend runs up to ``workers`` stages at once, each as its own process with an equal
share of the cores, as soon as the stages it starts from have finished; one worker runs the
stages in this process, with a progress bar. A stage that fails is reported with its error, the
stages that need it are skipped, and the others go on.
"""

from __future__ import annotations

import contextlib
import functools
import json
import multiprocessing
import os
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from plaid.config import ConfigError, differences, dump_yaml, to_dict
from plaid.experiment.config import ExperimentConfig, StageEval, check_methods
from plaid.experiment.plan import StageJob, chain_jobs, check_stage_names
from plaid.experiment.stage import job_missing_scores, read_result, run_stage, score_stages
from plaid.experiment.worker_terrains import (check_sendable, job_terrains, register,
                                              spawn_dumps)
from plaid.io import atomic_write_text
from plaid.train.config import RUNTIME_FIELDS

MANIFEST = "grid.json"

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


@dataclass
class Grid:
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
    any work starts."""
    methods = check_methods(methods if methods is not None else config.methods)
    seeds = tuple(int(s) for s in (seeds if seeds is not None else config.seeds))
    if not seeds:
        raise ConfigError("--seeds must name at least one seed")
    check_stage_names(config, methods)
    out = Path(out)
    chains = {m: {s: chain_jobs(m, s, config, out) for s in seeds} for m in methods}
    return Grid(config, out, methods, seeds, chains)


def config_changes(grid: Grid) -> list[str]:
    """The fields (dotted) where ``grid``'s config differs from the one its directory already
    holds, beside those that do not change the experiment; empty for a new directory."""
    from plaid.experiment.config import load_experiment

    path = grid.out / "experiment.yaml"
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
    changes = config_changes(grid)
    if changes and mode == "new":
        shown = ", ".join(changes[:8]) + (f" and {len(changes) - 8} more" if len(changes) > 8
                                          else "")
        raise ConfigError(f"{grid.out} holds an experiment with another config ({shown} "
                          f"{'differs' if len(changes) == 1 else 'differ'}); --extend adds "
                          f"this one's chains beside its own, --replace makes this config the "
                          f"experiment's, or use another --out")
    if changes and mode == "extend":
        _check_extension(grid)
    return orphaned_stages(grid) if mode == "replace" else []


def _check_extension(grid: Grid) -> None:
    """``--extend`` adds chains beside the directory's: over the same tasks, and none of them a
    (method, seed) the directory already holds with other stages (that would put two configs'
    results in one row of the report)."""
    path = grid.out / MANIFEST
    if not path.is_file():
        return
    old = json.loads(path.read_text())
    if old["tasks"] != list(grid.config.tasks):
        raise ConfigError(f"{grid.out} holds an experiment over the tasks {old['tasks']}, "
                          f"not {list(grid.config.tasks)}; use another --out")
    clash = [f"{method} seed {seed}" for method in grid.methods for seed in grid.seeds
             if str(seed) in old["chains"].get(method, {})
             and old["chains"][method][str(seed)] != [j.describe()
                                                     for j in grid.chains[method][seed]]]
    if clash:
        raise ConfigError(f"--extend adds chains beside {grid.out}'s own, and it already holds "
                          f"{', '.join(clash)} with another config; choose other --methods or "
                          f"--seeds, --replace to make this config the experiment's, or use "
                          f"another --out")


def write_manifest(grid: Grid, mode: str = "extend") -> Path:
    """``experiment.yaml`` and ``grid.json``; with ``mode`` extend, the chains of an earlier
    grid in the same directory (over the same tasks) are kept beside this one's."""
    path = grid.out / MANIFEST
    chains: dict[str, dict[str, list]] = {}
    methods: list[str] = []
    seeds: list[int] = []
    if path.is_file() and mode == "extend":
        old = json.loads(path.read_text())
        if old["tasks"] != list(grid.config.tasks):
            raise ConfigError(f"{grid.out} holds an experiment over the tasks {old['tasks']}, "
                              f"not {list(grid.config.tasks)}; use another --out")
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
    atomic_write_text(grid.out / "experiment.yaml", dump_yaml(to_dict(grid.config)))
    return atomic_write_text(path, json.dumps(manifest, indent=1) + "\n")


@dataclass
class Outcome:
    done: list[str] = field(default_factory=list)
    ran: list[str] = field(default_factory=list)
    rescored: list[str] = field(default_factory=list)
    """Stages trained earlier and only scored again (``ran`` has the stages trained)."""
    failed: dict[str, str] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    minutes: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failed and not self.skipped


def _run_job(job: StageJob, evaluation: StageEval, threads: int, progress: bool,
             terrains=()) -> dict:
    """Run ``job`` on ``threads`` cores; in a worker process, ``terrains`` are the
    registrations it was sent (:mod:`plaid.experiment.worker_terrains`), made first."""
    register(terrains)
    return run_stage(job, evaluation, progress=progress, torch_threads=threads,
                     physics_threads=threads)


def stage_minutes(result: dict) -> float:
    """Minutes a finished stage took: training and its evaluations over all the sessions it ran
    in, and the scoring (results written before ``total_minutes`` existed: the last session)."""
    return float(result.get("total_minutes", result["wall_minutes"]))


class _Progress:
    """Stages done, running and failed, and an estimate of the time left."""

    def __init__(self, jobs: list[StageJob], slots: int, log: Callable[[str], None],
                 label: Callable[[StageJob], str]):
        self.label = label
        self.total = len(jobs)
        self.steps = {j.dir: j.config.total_steps for j in jobs}
        self.slots = slots
        self.log = log
        self.finished_steps = 0
        self.finished_minutes = 0.0
        self.count = 0
        self.failed = 0

    def finish(self, job: StageJob, result: dict, ran: bool, running: int,
               rescored: bool = False) -> None:
        self.count += 1  # stages finished earlier also tell how long a step takes
        self.finished_steps += self.steps.pop(job.dir)
        self.finished_minutes += stage_minutes(result)
        scores = _scores_line(result)
        how = "scored again; trained earlier" if rescored else \
            f"{stage_minutes(result):.1f} min" if ran else "already done"
        self.log(f"[{self.count}/{self.total}] {self.label(job)}: {scores} ({how}); "
                 f"{self.state(running)}; {self.eta()}")

    def fail(self, job: StageJob, error: str, running: int) -> None:
        self.count += 1
        self.failed += 1
        self.steps.pop(job.dir, None)
        self.log(f"[{self.count}/{self.total}] {self.label(job)}: FAILED: "
                 f"{error.strip().splitlines()[-1]}; {self.state(running)}")

    def state(self, running: int) -> str:
        return (f"{self.count - self.failed} done, {running} running, {self.failed} failed, "
                f"{self.total - self.count - running} waiting")

    def eta(self) -> str:
        if not self.finished_steps:
            return "time left unknown until a stage finishes"
        left = sum(self.steps.values()) * self.finished_minutes / self.finished_steps
        return f"about {left / self.slots:.0f} min left"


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
            result = _run_job(job, self.evaluation, self.cores_per_stage, self.progress)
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

    def interrupt(signum, frame):
        if _JOB_RUNNING:
            raise KeyboardInterrupt(signal.Signals(signum).name)

    signal.signal(signal.SIGINT, interrupt)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGINT)
        while _JOB_RUNNING:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="plaid-grid-watch").start()


def _pool_job(job: StageJob, evaluation: StageEval, threads: int, terrains=()) -> dict:
    """:func:`_run_job` in a pool worker, marked as running for the worker's SIGINT."""
    global _JOB_RUNNING
    _JOB_RUNNING = True
    try:
        return _run_job(job, evaluation, threads, False, terrains)
    finally:
        _JOB_RUNNING = False


class ProcessPool(Backend):
    """``workers`` stages at once, each its own process with an equal share of the cores."""

    def __init__(self, evaluation: StageEval, workers: int):
        self.evaluation, self.slots = evaluation, workers
        self.cores = os.cpu_count() or 1
        self.cores_per_stage = max(1, self.cores // workers)
        self.pool = ProcessPoolExecutor(max_workers=workers,
                                        mp_context=multiprocessing.get_context("spawn"),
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
        processes = list((getattr(self.pool, "_processes", None) or {}).values())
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
    workers = max(1, int(workers or grid.config.workers))
    if workers == 1:
        return InProcess(grid.config.evaluation, progress)
    return ProcessPool(grid.config.evaluation, workers)


def run_grid(grid: Grid, workers: int | None = None, progress: bool = True,
             log: Callable[[str], None] = print, backend: Backend | None = None,
             mode: str = "extend") -> Outcome:
    """Run every unfinished stage of ``grid`` (see the module docstring) on ``backend``
    (default: the local one with ``workers``); ``mode`` as in :func:`write_manifest`."""
    backend = backend or local_backend(grid, workers, progress)
    jobs = grid.jobs
    backend.check(jobs)
    write_manifest(grid, mode)
    outcome = Outcome()
    tracker = _Progress(jobs, backend.slots, log, grid.label)
    start = time.perf_counter()
    log(f"grid: {len(grid.methods)} method(s) x {len(grid.seeds)} seed(s), {len(jobs)} distinct "
        f"stages, {backend.describe()}; output {grid.out}")
    pending = {j.dir: j for j in jobs}
    finished: set[Path] = set()
    broken: set[Path] = set()
    running = 0

    rescoring: set[Path] = set()  # trained earlier, scored again

    def settle(job: StageJob, result: dict | None, error: str | None, ran: bool):
        if error is None:
            finished.add(job.dir)
            which = outcome.done if not ran else \
                outcome.rescored if job.dir in rescoring else outcome.ran
            which.append(grid.label(job))
            tracker.finish(job, result, ran, running, rescored=ran and job.dir in rescoring)
        else:
            broken.add(job.dir)
            outcome.failed[grid.label(job)] = error
            tracker.fail(job, error, running)

    def ready() -> list[StageJob]:
        out = []
        for d, job in list(pending.items()):
            if any(dep in broken for dep in job.depends):
                pending.pop(d)
                broken.add(d)
                outcome.skipped.append(grid.label(job))
                log(f"skipped {grid.label(job)}: a stage it needs failed")
            elif all(dep in finished for dep in job.depends):
                out.append(job)
        return out

    evaluation = grid.config.evaluation
    at_end = backend.score_at_end
    for job in list(pending.values()):  # finished earlier: nothing to run (or only to score)
        result = read_result(job.dir)
        if result is not None and (at_end or not job_missing_scores(job, result, evaluation)):
            pending.pop(job.dir)
            settle(job, result, None, False)
        elif result is not None:
            rescoring.add(job.dir)
    interrupted = False
    try:
        with _signals_interrupt():
            while pending or running:
                for job in ready():
                    if running >= backend.slots:
                        break
                    pending.pop(job.dir)
                    what = "rescoring (trained earlier)" if job.dir in rescoring else "running"
                    log(f"{what} {grid.label(job)} -> {job.dir}")
                    backend.submit(job)
                    running += 1
                if not running:
                    break
                for job, result, error in backend.wait():
                    running -= 1
                    settle(job, result, error, True)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        backend.close(interrupted)
    if at_end:
        with _signals_interrupt():
            _score_at_end(grid, [j for j in jobs if j.dir in finished], outcome, log)
    outcome.minutes = (time.perf_counter() - start) / 60.0
    return outcome


@contextlib.contextmanager
def _signals_interrupt():
    """SIGINT and SIGTERM raise ``KeyboardInterrupt`` meanwhile (in the main thread), so that
    the grid stops its stages and says how to resume instead of dying with them running. Both
    are installed whatever the process inherited (a shell starts background jobs with SIGINT
    ignored), as training installs its own."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _score_at_end(grid: Grid, jobs: list[StageJob], outcome: Outcome,
                  log: Callable[[str], None]) -> None:
    """``evaluation.score_at: end``: every finished stage that misses scores, scored in one
    pass in this process (``plaid.experiment.stage.score_stages``); a failure of the pass is
    the outcome's, under ``scoring``."""
    evaluation = grid.config.evaluation
    todo = [j for j in jobs
            if job_missing_scores(j, read_result(j.dir), evaluation)]
    if not todo:
        return
    log(f"scoring {len(todo)} stage(s) in one pass")
    start = time.perf_counter()
    try:
        updated = score_stages(todo, evaluation)
    except Exception:  # noqa: BLE001 - reported like a stage's failure
        outcome.failed["scoring"] = traceback.format_exc()
        log(f"scoring: FAILED: {outcome.failed['scoring'].strip().splitlines()[-1]}")
        return
    for job in todo:
        result = updated.get(job.dir)
        if result is not None:
            log(f"scored {grid.label(job)}: {_scores_line(result)}")
    log(f"scored {len(todo)} stage(s) in {(time.perf_counter() - start) / 60.0:.1f} min")


def _scores_line(result: dict) -> str:
    """A stage's scores on the tasks it learned, for the log (or that it is scored later)."""
    return ", ".join(f"{t} {result['scores'][t]['score']:.3f}" for t in result["tasks"]
                     if t in result["scores"]) or "not scored yet"
