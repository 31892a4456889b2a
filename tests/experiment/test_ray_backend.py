"""The grid on a local Ray instance with 2 CPUs: the local backend's results, worker deaths
retried, failures reported."""

import json
import os
import signal
import sys
import threading
import time

import pytest
import yaml

from plaid.cli import main
from plaid.experiment.grid import build_grid
from plaid.experiment.scheduler import run_grid
from plaid.experiment.stage import read_result
from plaid.train.checkpoint import load_checkpoint

from .test_backends import pavement  # noqa: F401 (a fixture)
from .test_grid import STEPS, TINY, scores, tiny

ray = pytest.importorskip("ray")

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]

FAULT_STAGE = "tl_steps"  # only the fault test's grid has this stage


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """One local Ray instance for the module; its workers end themselves once in the middle of
    a ``tl_steps`` stage (the fault hook), the marker file saying when that happened."""
    marker = tmp_path_factory.mktemp("fault") / "exited"
    env = {"PLAID_FAULT_EXIT": f"{FAULT_STAGE}:{marker}"}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             configure_logging=False, runtime_env={"env_vars": env})
    yield marker
    ray.shutdown()


def ray_backend(config, retries=2):
    from plaid.experiment.ray_backend import RayBackend

    return RayBackend(config.evaluation, cpus_per_stage=1, retries=retries)


def test_a_tiny_grid_on_ray_gives_the_local_results(tmp_path, cluster):
    config = tiny()
    methods = ["plaid", "multitasker", "tl-only"]
    local = run_grid(build_grid(config, tmp_path / "local", methods, [0]), progress=False,
                     log=lambda _: None)
    logs = []
    on_ray = run_grid(build_grid(config, tmp_path / "ray", methods, [0]), log=logs.append,
                      backend=ray_backend(config))
    assert local.ok and on_ray.ok and len(on_ray.ran) == 4
    assert "Ray: 2 stage(s) at a time" in logs[0]
    assert scores(tmp_path / "ray") == scores(tmp_path / "local")
    again = run_grid(build_grid(config, tmp_path / "ray", methods, [0]), log=lambda _: None,
                     backend=ray_backend(config))
    assert again.ran == [] and len(again.done) == 4  # finished stages are skipped


def test_on_ray_each_stage_is_scored_by_its_own_task_even_with_score_at_end(tmp_path, cluster):
    config = tiny(evaluation={"episodes": 2, "final_episodes": 3, "seconds": 0.5,
                              "score_at": "end"})
    logs = []
    on_ray = run_grid(build_grid(config, tmp_path / "ray", ["plaid"], [0]), log=logs.append,
                      backend=ray_backend(config))
    assert on_ray.ok and len(on_ray.ran) == 3
    assert not any("not scored yet" in line or "one pass" in line for line in logs)
    local = run_grid(build_grid(config, tmp_path / "local", ["plaid"], [0]), progress=False,
                     log=lambda _: None)  # scored at the end, here
    assert local.ok and scores(tmp_path / "ray") == scores(tmp_path / "local")


def test_a_killed_worker_is_retried_from_its_checkpoint_and_nothing_is_lost(tmp_path, cluster):
    config = _with_train(tiny(tasks=["flat", "steps"], transfer={"steps": STEPS * 6}),
                         {"checkpoint_every": STEPS * 2, "eval_every": STEPS * 2})
    assert not cluster.exists()
    outcome = run_grid(build_grid(config, tmp_path / "ray", ["plaid"], [0]),
                       log=lambda _: None, backend=ray_backend(config))
    assert cluster.exists(), "the fault hook never ended a worker"
    assert outcome.ok and len(outcome.ran) == 3
    clean = run_grid(build_grid(config, tmp_path / "clean", ["plaid"], [0]), progress=False,
                     log=lambda _: None)
    assert clean.ok
    assert scores(tmp_path / "ray") == scores(tmp_path / "clean")


def test_a_stage_that_keeps_failing_is_reported_and_the_others_finish(tmp_path, cluster):
    config = tiny()
    grid = build_grid(config, tmp_path, ["plaid", "multitasker"], [0])
    broken = {j.stage.name: j for j in grid.chains["plaid"][0]}["tl_incline"]
    (broken.dir / "checkpoints").mkdir(parents=True)
    (broken.dir / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    outcome = run_grid(grid, log=lambda _: None, backend=ray_backend(config, retries=1))
    assert list(outcome.failed) == ["tl_incline seed 0 (plaid)"]
    assert "latest.pt" in outcome.failed["tl_incline seed 0 (plaid)"]
    assert outcome.skipped == ["distill_incline seed 0 (plaid)"]
    assert all(read_result(j.dir) is not None for j in grid.chains["multitasker"][0])


def test_a_terrain_registered_here_reaches_the_ray_workers(tmp_path, cluster, pavement):
    config = tiny(tasks=[pavement])
    outcome = run_grid(build_grid(config, tmp_path, ["plaid"], [0]), log=lambda _: None,
                       backend=ray_backend(config))
    assert outcome.ok, outcome.failed
    assert set(scores(tmp_path).popitem()[1]) == {pavement, "mixed"}


def test_a_stop_on_ray_stops_the_stage_at_the_end_of_its_update_with_a_checkpoint(
        tmp_path, cluster):
    """SIGINT to the driver while a stage trains on Ray: the stage stops as on the local pool,
    at the end of its update, and its checkpoint (the only one: checkpoint_every is past the
    budget) holds the last update it logged."""
    config = _with_train(tiny(tasks=["flat"], first={"steps": STEPS * 2000}),
                         {"checkpoint_every": STEPS * 4000})
    grid = build_grid(config, tmp_path, ["plaid"], [0])
    (job,) = grid.jobs
    log = job.dir / "progress.csv"

    def interrupt_when_it_trains() -> None:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            if log.is_file() and len(log.read_text().splitlines()) > 2:
                os.kill(os.getpid(), signal.SIGINT)
                return
            time.sleep(0.05)

    threading.Thread(target=interrupt_when_it_trains, daemon=True).start()
    with pytest.raises(KeyboardInterrupt):
        run_grid(grid, log=lambda _: None, backend=ray_backend(config))
    assert read_result(job.dir) is None  # stopped, not finished
    logged = int(log.read_text().splitlines()[-1].split(",")[0])
    assert logged < STEPS * 2000
    saved = load_checkpoint(job.dir / "checkpoints" / "latest.pt")["trainer"]["steps"]
    assert saved == logged


def test_workers_caps_the_stages_ray_runs_at_once(tmp_path, cluster, capsys):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(dict(TINY, tasks=["flat", "incline"],
                                        cluster={"cpus_per_stage": 1})))  # room for 2
    assert main(["experiment", str(path), "--out", str(tmp_path / "out"), "--backend", "ray",
                 "--methods", "parallel", "--workers", "1", "--no-report",
                 "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "Ray: 1 stage(s) at a time, 1 CPUs each, on 2 CPUs" in out
    assert json.loads(out.strip().splitlines()[-1])["stages_run"] == 3


def _with_train(config, fields):
    from plaid.config import from_dict, to_dict
    from plaid.experiment.config import ExperimentConfig

    data = to_dict(config)
    data["train"].update(fields)
    return from_dict(ExperimentConfig, data)


def test_without_ray_the_backend_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    config = tmp_path / "tiny.yaml"
    config.write_text("tasks: [flat]\n")
    assert main(["experiment", str(config), "--out", str(tmp_path / "out"),
                 "--backend", "ray"]) == 2
    assert "pip install 'plaid[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "out" / "stages").exists()
