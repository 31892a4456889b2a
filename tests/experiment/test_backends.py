"""This machine's backends: a pool of worker processes gives one worker's results, reaches
terrains registered here, and passes a stop to its stages, which stop with checkpoints."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from plaid.experiment.grid import build_grid
from plaid.experiment.scheduler import run_grid
from plaid.experiment.stage import read_result
from plaid.train.checkpoint import load_checkpoint

from .test_grid import STEPS, TINY, scores, tiny

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.mark.slow
def test_two_workers_give_the_results_of_one(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    run_grid(build_grid(tiny(), one, ["plaid", "parallel"], [0]), workers=1, progress=False,
             log=lambda _: None)
    outcome = run_grid(build_grid(tiny(), two, ["plaid", "parallel"], [0]), workers=2,
                       progress=False, log=lambda _: None)
    assert outcome.ok
    assert scores(one) == scores(two)


@pytest.fixture
def pavement():
    """A terrain registered in this process, as a user's script registers one: flat ground
    under another name (its generator and config are plaid's, importable by every worker)."""
    from plaid.physics.terrain import TERRAINS, register_terrain, terrain_spec

    flat = terrain_spec("flat")
    register_terrain("pavement", flat.generate, flat.config)
    yield "pavement"
    TERRAINS.pop("pavement")


@pytest.mark.slow
def test_a_terrain_registered_here_reaches_the_pool_workers(tmp_path, pavement):
    grid = build_grid(tiny(tasks=["flat", pavement]), tmp_path, ["tl-only"], [0])
    outcome = run_grid(grid, workers=2, progress=False, log=lambda _: None)
    assert outcome.ok, outcome.failed
    final = read_result(grid.chains["tl-only"][0][-1].dir)
    assert set(final["scores"]) == {"flat", pavement, "mixed"}


def test_a_terrain_no_worker_can_receive_is_refused_before_any_work(tmp_path):
    from plaid.config import ConfigError
    from plaid.physics.terrain import TERRAINS, FlatConfig, register_terrain

    register_terrain("doodle", lambda rng, x, cfg: 0.0 * x, FlatConfig)
    try:
        grid = build_grid(tiny(tasks=["flat", "doodle"]), tmp_path / "out", ["tl-only"], [0])
        with pytest.raises(ConfigError, match="terrain 'doodle' was registered in this "
                                              "process .* 'plaid.terrains' entry point"):
            run_grid(grid, workers=2, progress=False, log=lambda _: None)
        assert not (tmp_path / "out").exists()
    finally:
        TERRAINS.pop("doodle")


def _children(pid: int) -> set[int]:
    """The live child processes of ``pid`` (Linux's /proc)."""
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return {int(c) for c in path.read_text().split()} if path.exists() else set()


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in status  # a zombie has ended


def _long_grid(tmp_path: Path, out: Path) -> subprocess.Popen:
    """``plaid experiment`` of two long stages on two workers, in a session of its own."""
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(dict(TINY, first={"steps": STEPS * 2000})))
    return subprocess.Popen([sys.executable, "-m", "plaid.cli", "experiment", str(path),
                             "--methods", "parallel", "--seeds", "0", "--workers", "2",
                             "--no-report", "--no-progress", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def test_a_pool_workers_sigint_stops_its_stage_and_is_ignored_while_idle():
    # what a worker does with the grid's SIGINT outside training (loading, scoring): stop
    code = """
import os, signal, time
from plaid.experiment import backends
backends._worker_start(os.getppid())
os.kill(os.getpid(), signal.SIGINT); time.sleep(0.2)   # idle: ignored
print("idle: went on", flush=True)
backends._JOB_RUNNING = True
try:
    os.kill(os.getpid(), signal.SIGINT); time.sleep(5)
    print("running: went on")
except KeyboardInterrupt as err:
    print("running: stopped by", err)
print("group leader:", os.getpgrp() == os.getpid())
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True).stdout.splitlines()
    assert out == ["idle: went on", "running: stopped by SIGINT", "group leader: True"]


@pytest.mark.slow
def test_a_signal_before_the_workers_start_their_stages_stops_the_grid(tmp_path, signal_when):
    out = tmp_path / "out"
    proc = _long_grid(tmp_path, out)
    workers: set[int] = set()

    def ready() -> bool:  # two workers, before their stages train
        workers.update(_children(proc.pid))
        return len(workers) >= 3  # and the resource tracker

    start = time.monotonic()
    err = signal_when(proc, ready, lambda: proc.send_signal(signal.SIGINT), wait=60)
    assert proc.returncode == 130, err
    assert time.monotonic() - start < 60  # not the stages' whole budgets
    time.sleep(1.0)
    assert not [pid for pid in workers if _alive(pid)]
    assert not list(out.glob("stages/*/result.json"))


@pytest.mark.slow
@pytest.mark.parametrize("sig, group", [(signal.SIGINT, False), (signal.SIGTERM, False),
                                        (signal.SIGINT, True)])
def test_a_signal_to_a_grid_of_two_workers_stops_both_stages_with_checkpoints(
        tmp_path, signal_when, sig, group):
    """The signal goes to the grid's process alone (as ``kill`` sends it) or to its process
    group (a terminal's Ctrl-C): the grid passes it to its workers, each stage stops at the
    end of its update with a checkpoint (its log's last update, nothing lost), the command
    says how to resume and exits 128 + the signal's number, and no worker is left running."""
    out = tmp_path / "out"
    proc = _long_grid(tmp_path, out)
    workers: set[int] = set()

    def ready() -> bool:  # both stages have logged an update
        logs = list((out / "stages").glob("rl_*/progress.csv"))
        return len(logs) == 2 and all(len(p.read_text().splitlines()) > 2 for p in logs)

    def send() -> None:
        workers.update(_children(proc.pid))
        if group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)

    err = signal_when(proc, ready, send, wait=90, ready_within=180)
    assert proc.returncode == 128 + sig, err  # 130 for SIGINT, 143 for SIGTERM
    assert err.splitlines()[-1] == (f"plaid experiment: stopped by {signal.Signals(sig).name}; "
                                    f"finished stages are kept, and a stopped one continues "
                                    f"from its checkpoint; resume with the same command again")
    stages = sorted((out / "stages").glob("rl_*"))
    assert len(stages) == 2 and all((d / "checkpoints" / "latest.pt").is_file() for d in stages)
    assert all(read_result(d) is None for d in stages)  # stopped, not finished
    for d in stages:  # the checkpoint is the end of the last update logged
        logged = int((d / "progress.csv").read_text().splitlines()[-1].split(",")[0])
        saved = load_checkpoint(d / "checkpoints" / "latest.pt")["trainer"]["steps"]
        assert saved == logged
    time.sleep(1.0)
    assert workers and not [pid for pid in workers if _alive(pid)]
