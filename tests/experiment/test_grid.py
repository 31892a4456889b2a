"""The grid on the local backend: stages run once, resume after a kill, and fail alone (the
pool of workers: test_backends.py; the directory policy: test_directory.py)."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from plaid.config import from_dict
from plaid.experiment.config import METHODS, ExperimentConfig, StageEval
from plaid.experiment.grid import build_grid
from plaid.experiment.manifest import load_grid
from plaid.experiment.measures import summary
from plaid.experiment.scheduler import run_grid
from plaid.experiment.stage import missing_scores, read_result
from plaid.provenance import cpu_model

STEPS = 4 * 16  # env steps per update of the tiny config

TINY = {
    "tasks": ["flat", "incline"],
    "first": {"steps": STEPS * 2}, "transfer": {"steps": STEPS * 2},
    "multitask": {"steps": STEPS * 2}, "distill": {"steps": STEPS * 2},
    "train": {
        "num_envs": 4, "torch_threads": 1, "physics_threads": 1,
        "ppo": {"num_steps": 16, "epochs": 1, "minibatch_size": 64},
        "distill": {"num_steps": 16, "epochs": 1, "minibatch_size": 32, "anneal_updates": 2,
                    "dataset_size": 1000},
        "net": {"hidden": [32, 32]},
        "eval_every": 0, "eval_episodes": 2, "eval_seconds": 0.5,
    },
    "evaluation": {"episodes": 2, "final_episodes": 3, "seconds": 0.5},
}

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def tiny(**changes) -> ExperimentConfig:
    return from_dict(ExperimentConfig, {**TINY, **changes})


def scores(out: Path) -> dict:
    """Every finished stage's scores, by directory name."""
    return {d.name: read_result(d)["scores"] for d in sorted((out / "stages").iterdir())
            if read_result(d) is not None}


def test_a_grid_runs_every_distinct_stage_once_and_writes_its_manifest(tmp_path):
    grid = build_grid(tiny(), tmp_path, METHODS, [0])
    assert len(grid.jobs) == 7  # rl_flat and tl_incline are shared
    logs = []
    outcome = run_grid(grid, progress=False, log=logs.append)
    assert outcome.ok and len(outcome.ran) == 7
    manifest = json.loads((tmp_path / "grid.json").read_text())
    assert manifest["tasks"] == ["flat", "incline"]
    assert manifest["eval_tasks"] == ["flat", "incline", "mixed"]
    assert [s["name"] for s in manifest["chains"]["plaid"]["0"]] == [
        "rl_flat", "tl_incline", "distill_incline"]
    for method in METHODS:
        for entry in manifest["chains"][method]["0"]:
            result = read_result(tmp_path / entry["dir"])
            assert result["stage"] == entry["name"]
            assert set(result["scores"]) == {"flat", "incline", "mixed"}
            assert all(0 <= s["score"] <= 1 for s in result["scores"].values())
            # trained in one session, and where: this machine, the learner's dtype
            assert result["resumed"] is False
            assert result["provenance"]["cpu"] == cpu_model()
            assert result["provenance"]["update_dtype"] == "float32"
            # strict JSON: no NaN or Infinity
            text = (tmp_path / entry["dir"] / "result.json").read_text()
            json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in result.json"))
    assert any("[7/7]" in line and "7 done, 0 running, 0 failed, 0 waiting" in line
               for line in logs)
    # the same command again recomputes nothing
    before = {d.name: (d / "result.json").stat().st_mtime_ns
              for d in (tmp_path / "stages").iterdir()}
    again = run_grid(build_grid(tiny(), tmp_path, METHODS, [0]), progress=False,
                     log=lambda _: None)
    assert again.ok and again.ran == [] and len(again.done) == 7
    assert {d.name: (d / "result.json").stat().st_mtime_ns
            for d in (tmp_path / "stages").iterdir()} == before


def test_a_second_command_adds_its_chains_to_the_manifest(tmp_path):
    run_grid(build_grid(tiny(), tmp_path, ["plaid"], [0]), progress=False, log=lambda _: None)
    run_grid(build_grid(tiny(), tmp_path, ["tl-only"], [1]), progress=False, log=lambda _: None)
    manifest = json.loads((tmp_path / "grid.json").read_text())
    assert manifest["methods"] == ["plaid", "tl-only"] and manifest["seeds"] == [0, 1]
    assert set(manifest["chains"]["plaid"]) == {"0"} and set(manifest["chains"]["tl-only"]) == {"1"}
    with pytest.raises(ValueError, match="holds an experiment over the tasks"):
        run_grid(build_grid(tiny(tasks=["flat"]), tmp_path, ["plaid"], [0]), progress=False)


def test_a_failing_stage_is_reported_and_the_rest_of_the_grid_goes_on(tmp_path):
    grid = build_grid(tiny(), tmp_path, ["plaid", "multitasker"], [0])
    broken = {j.stage.name: j for j in grid.chains["plaid"][0]}["tl_incline"]
    (broken.dir / "checkpoints").mkdir(parents=True)
    (broken.dir / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    logs = []
    outcome = run_grid(grid, progress=False, log=logs.append)
    assert list(outcome.failed) == ["tl_incline seed 0 (plaid)"]
    assert "latest.pt" in outcome.failed["tl_incline seed 0 (plaid)"]
    assert outcome.skipped == ["distill_incline seed 0 (plaid)"]
    assert any("FAILED" in line and "1 failed" in line for line in logs)
    multi = grid.chains["multitasker"][0]
    assert all(read_result(j.dir) is not None for j in multi)


@pytest.mark.slow
def test_a_killed_grid_resumes_with_nothing_lost_or_recomputed(tmp_path):
    """SIGKILL the experiment command in the middle of its second stage, run it again, and get
    exactly the results of a run that was never stopped."""
    config = dict(TINY, first={"steps": STEPS * 2}, transfer={"steps": STEPS * 12})
    config["train"] = dict(TINY["train"], checkpoint_every=STEPS * 2)
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(config))
    command = [sys.executable, "-m", "plaid.cli", "experiment", str(path), "--methods",
               "plaid", "--seeds", "0", "--no-report", "--no-progress"]

    killed = tmp_path / "killed"
    proc = subprocess.Popen(command + ["--out", str(killed)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    first = second = None
    while time.monotonic() < deadline and proc.poll() is None:
        stages = sorted((killed / "stages").glob("*")) if (killed / "stages").exists() else []
        first = next((d for d in stages if d.name.startswith("rl_flat")), None)
        second = next((d for d in stages if d.name.startswith("tl_incline")), None)
        if second is not None and (second / "checkpoints" / "latest.pt").is_file():
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert second is not None and read_result(second) is None, "not killed mid-stage"
    first_done = (first / "result.json").stat().st_mtime_ns

    resumed = subprocess.run(command + ["--out", str(killed)], capture_output=True,
                             text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads(resumed.stdout.strip().splitlines()[-1])
    assert summary["stages_already_done"] == 1 and summary["stages_run"] == 2
    assert (first / "result.json").stat().st_mtime_ns == first_done
    # the stage that was killed says so; the one that finished before did not resume
    assert read_result(second)["resumed"] is True and read_result(first)["resumed"] is False

    clean = tmp_path / "clean"
    subprocess.run(command + ["--out", str(clean)], check=True, capture_output=True,
                   timeout=300)
    assert scores(killed) == scores(clean) and len(scores(clean)) == 3


def test_a_stage_killed_before_its_first_checkpoint_starts_again(tmp_path):
    grid = build_grid(tiny(tasks=["flat"]), tmp_path, ["plaid"], [0])
    (job,) = grid.jobs
    job.dir.mkdir(parents=True)
    (job.dir / "progress.csv").write_text("steps\n64\n")  # logs of a run that never saved
    assert run_grid(grid, progress=False, log=lambda _: None).ok
    rows = (job.dir / "progress.csv").read_text().splitlines()
    assert rows[0].startswith("steps") and len(rows) == 3  # two updates, from scratch
    assert read_result(job.dir)["summary"]["steps"] == STEPS * 2


@pytest.mark.parametrize("intermediate", ["learned", "experts"])
def test_intermediate_scoring_and_distillations_without_evaluation_run_and_report(
        tmp_path, intermediate):
    from plaid.experiment.report import write_report

    config = tiny(tasks=["flat", "incline", "steps"],
                  evaluation={**TINY["evaluation"], "intermediate": intermediate},
                  stages={"distill_incline": {"eval_episodes": 0}})
    grid = build_grid(config, tmp_path, ["plaid"], [0])
    outcome = run_grid(grid, progress=False, log=lambda _: None)
    assert outcome.ok
    dirs = {d.name.split("-")[0]: d for d in (tmp_path / "stages").iterdir()}
    by_stage = {name: read_result(d) for name, d in dirs.items()}
    assert set(by_stage["rl_flat"]["scores"]) == {"flat"}
    assert set(by_stage["tl_incline"]["scores"]) == {"incline"}
    assert set(by_stage["tl_steps"]["scores"]) == {"steps"}
    middle = by_stage["distill_incline"]  # a distillation between: learned scores it, experts not
    assert set(middle["scores"]) == ({"flat", "incline"} if intermediate == "learned" else set())
    final = by_stage["distill_steps"]
    assert set(final["scores"]) == {"flat", "incline", "steps", "mixed"}
    assert all(s["episodes"] == 3 for s in final["scores"].values())
    # the distillation was never evaluated while it trained; its scoring is its only measure
    assert middle["summary"]["eval_minutes"] == 0.0 and middle["summary"]["success"] is None
    assert (dirs["distill_incline"] / "checkpoints" / "best.pt").is_file()
    report = write_report(tmp_path)
    assert report.is_file()
    assert summary(load_grid(tmp_path), "plaid")["forgetting"]["incline"] is not None


def test_scoring_every_stage_at_the_end_gives_the_numbers_of_scoring_each_as_it_ends(tmp_path):
    each, end = tmp_path / "each", tmp_path / "end"
    assert run_grid(build_grid(tiny(), each, ["plaid"], [0]), progress=False,
                    log=lambda _: None).ok
    logs = []
    at_end = tiny(evaluation={**TINY["evaluation"], "score_at": "end"})
    outcome = run_grid(build_grid(at_end, end, ["plaid"], [0]), progress=False,
                       log=logs.append)
    assert outcome.ok and len(outcome.ran) == 3
    assert scores(end) == scores(each) and len(scores(end)) == 3
    # the stages finished unscored, then one pass scored the three
    assert sum("not scored yet" in line for line in logs) == 3
    assert "scoring 3 stage(s) in one pass" in logs
    results = [read_result(d) for d in sorted((end / "stages").iterdir())]
    for r in results:  # each stage's share of the pass is in its minutes
        assert r["score_minutes"] > 0
        assert r["total_minutes"] == pytest.approx(
            r["summary"]["minutes"] + r["summary"]["eval_minutes"] + r["score_minutes"],
            abs=2e-3)


def test_a_run_stopped_before_its_scoring_at_the_end_only_scores_when_run_again(tmp_path):
    at_end = tiny(evaluation={**TINY["evaluation"], "score_at": "end"})
    assert run_grid(build_grid(at_end, tmp_path, ["plaid"], [0]), progress=False,
                    log=lambda _: None).ok
    scored = scores(tmp_path)
    for d in (tmp_path / "stages").iterdir():  # as if killed after training, before scoring
        result = read_result(d)
        result.update(scores={}, score_minutes=0.0)
        (d / "result.json").write_text(json.dumps(result))
    trained = {d.name: (d / "checkpoints" / "best.pt").stat().st_mtime_ns
               for d in (tmp_path / "stages").iterdir()}
    logs = []
    again = run_grid(build_grid(at_end, tmp_path, ["plaid"], [0]), progress=False,
                     log=logs.append)
    assert again.ok and again.ran == [] and len(again.done) == 3
    assert scores(tmp_path) == scored
    assert {d.name: (d / "checkpoints" / "best.pt").stat().st_mtime_ns
            for d in (tmp_path / "stages").iterdir()} == trained
    assert "scoring 3 stage(s) in one pass" in logs


@pytest.mark.parametrize("score_at", ["stage", "end"])
def test_scores_made_with_other_scoring_settings_are_made_again_and_training_is_kept(
        tmp_path, score_at):
    first = tiny(evaluation={**TINY["evaluation"], "score_at": score_at})
    assert run_grid(build_grid(first, tmp_path, ["plaid"], [0]), progress=False,
                    log=lambda _: None).ok
    before = scores(tmp_path)
    for by_task in before.values():
        for score in by_task.values():
            assert score["scoring"] == {"seconds": 0.5, "seed": 2000, "success_fraction": 0.8,
                                        "checkpoint": "best"}
    trained = {d.name: (d / "checkpoints" / "best.pt").stat().st_mtime_ns
               for d in (tmp_path / "stages").iterdir()}
    # what --replace with another episode length leaves: the same stages (keys), new scoring
    shorter = tiny(evaluation={**TINY["evaluation"], "score_at": score_at, "seconds": 0.3})
    logs = []
    again = run_grid(build_grid(shorter, tmp_path, ["plaid"], [0]), progress=False,
                     log=logs.append)
    assert again.ok and again.ran == []  # scored again, not trained
    if score_at == "stage":  # each stage scores itself again, and says so
        assert len(again.rescored) == 3 and again.done == []
        assert sum(line.startswith("rescoring (trained earlier) ") for line in logs) == 3
        assert sum("(scored again; trained earlier)" in line for line in logs) == 3
    else:  # done, then the one pass at the end scores them
        assert len(again.done) == 3 and "scoring 3 stage(s) in one pass" in logs
    assert {d.name: (d / "checkpoints" / "best.pt").stat().st_mtime_ns
            for d in (tmp_path / "stages").iterdir()} == trained
    after = scores(tmp_path)
    assert after.keys() == before.keys()
    for name, by_task in after.items():
        assert by_task.keys() == before[name].keys()
        for task, score in by_task.items():
            assert score["scoring"]["seconds"] == 0.3
            assert score["seconds"] <= 0.3 + 1e-9 < before[name][task]["seconds"] + 1e-9
    # a fresh directory scored at 0.3 s gives the same numbers
    fresh = tmp_path / "fresh"
    assert run_grid(build_grid(shorter, fresh, ["plaid"], [0]), progress=False,
                    log=lambda _: None).ok
    assert scores(fresh) == after


def test_missing_scores_by_task_episodes_and_settings():
    settings = {"seconds": 100.0, "seed": 2000, "success_fraction": 0.8, "checkpoint": "best"}
    result = {"scores": {
        "flat": {"success": 1.0, "episodes": 30, "scoring": settings},
        "steps": {"success": 1.0, "episodes": 10, "scoring": settings},
        "slopes": {"success": 1.0, "episodes": 20, "scoring": {**settings, "seed": 7}},
        "gaps": {"success": 1.0, "episodes": 20},  # an older plaid's: no settings
        "incline": {"score": 0.5, "episodes": 20, "scoring": settings},  # no success
    }}
    tasks = ["flat", "steps", "slopes", "gaps", "incline", "mixed"]
    evaluation = StageEval(episodes=20, seconds=100.0, seed=2000)
    assert missing_scores(result, tasks, 20, evaluation) == [
        "steps", "slopes", "gaps", "incline", "mixed"]  # flat: more episodes than asked
    assert missing_scores(result, tasks, 20) == ["steps", "incline", "mixed"]
    assert missing_scores(result, tasks, 10, StageEval(seed=7)) == [
        "flat", "steps", "gaps", "incline", "mixed"]


def test_score_at_must_name_stage_or_end():
    with pytest.raises(Exception, match="score_at must be one of stage, end"):
        tiny(evaluation={**TINY["evaluation"], "score_at": "later"})


@pytest.mark.parametrize("own, share, expected", [
    ((2, 0), (2, 2), (2, 2)),    # the defaults on 2 cores: the main job's
    ((1, 0), (2, 2), (1, 2)),    # one torch thread asked for: kept (bit-exact resumes)
    ((2, 0), (1, 1), (1, 1)),    # two workers on 2 cores: capped at the share
    ((4, 3), (8, 8), (4, 3)),    # a bigger machine: the config's counts
    ((2, 0), (None, None), (2, 0)),  # no share: as configured
])
def test_a_stage_runs_on_its_configs_threads_capped_at_its_share(own, share, expected):
    from plaid.experiment.stage import stage_threads
    from plaid.train.runner import TrainConfig

    config = TrainConfig(torch_threads=own[0], physics_threads=own[1])
    got = stage_threads(config, *share)
    assert (got.torch_threads, got.physics_threads) == expected


def test_a_stage_records_the_dtype_its_learner_updates_in(monkeypatch):
    import dataclasses

    from plaid.algos import base
    from plaid.experiment.stage import update_dtype
    from plaid.train.config import TrainConfig

    config = TrainConfig()
    assert update_dtype(config) == "float32"
    bf16 = dataclasses.replace(config, ppo=dataclasses.replace(config.ppo,
                                                               update_dtype="bfloat16"))
    assert update_dtype(bf16) == "bfloat16"
    assert update_dtype(dataclasses.replace(bf16, algo="ptd")) == "float32"  # PTD: float32
    auto = dataclasses.replace(config, ppo=dataclasses.replace(config.ppo, update_dtype="auto"))
    for native, dtype in ((True, "bfloat16"), (False, "float32")):
        monkeypatch.setattr(base, "native_bfloat16", lambda n=native: n)
        assert update_dtype(auto) == dtype
