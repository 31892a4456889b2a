"""Running a grid: every unfinished stage, each as soon as the stages it needs have finished.

    outcome = run_grid(build_grid(load_experiment("plaid"), "out/grid"), workers=2)

:func:`run_grid` writes the directory's ``experiment.yaml`` and ``grid.json``
(:mod:`plaid.experiment.manifest`), skips the stages that finished earlier, and hands the others
to a backend (:mod:`plaid.experiment.backends`, :mod:`plaid.experiment.ray_backend`) as their
inputs finish, up to the backend's slots at once, with a line per finished stage: the stages
done, running and failed, and an estimate of the time left. A stage that fails is reported with
its error, the stages that need it are skipped, and the others go on. A stop (Ctrl-C, SIGTERM)
stops the running stages, each at the end of its update with a checkpoint, and raises
``KeyboardInterrupt``; the same command again continues.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from plaid.compat import stage_minutes
from plaid.experiment.backends import Backend, local_backend
from plaid.experiment.grid import Grid
from plaid.experiment.manifest import write_manifest
from plaid.experiment.plan import StageJob
from plaid.experiment.stage import job_missing_scores, read_result, score_stages
from plaid.runtime import SignalGuard


@dataclass
class Outcome:
    """What a run of the grid did, each stage by its label (:meth:`Grid.label`)."""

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


def run_grid(grid: Grid, workers: int | None = None, progress: bool = True,
             log: Callable[[str], None] = print, backend: Backend | None = None,
             mode: str = "extend") -> Outcome:
    """Run every unfinished stage of ``grid`` (see the module docstring) on ``backend``
    (default: the local one with ``workers``); ``mode`` as in
    :func:`plaid.experiment.manifest.write_manifest`."""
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
        # SIGINT and SIGTERM raise KeyboardInterrupt meanwhile (whatever the process inherited: a
        # shell starts background jobs with SIGINT ignored), so that the grid stops its stages
        # and says how to resume instead of dying with them running
        with SignalGuard(defer=0):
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
        with SignalGuard(defer=0):
            _score_at_end(grid, [j for j in jobs if j.dir in finished], outcome, log)
    outcome.minutes = (time.perf_counter() - start) / 60.0
    return outcome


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
