"""`plaid experiment`, `plaid report`, `plaid add-skill` and `plaid run` at tiny sizes."""

import json

import pytest
import yaml

from plaid.cli import main
from plaid.experiment.stage import read_result
from plaid.physics.terrain import TERRAINS, FlatConfig, register_terrain

from .test_grid import TINY

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture
def tiny_yaml(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(dict(TINY, tasks=["flat"])))
    return path


def last_json(capsys) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


@pytest.mark.parametrize("argv, match", [
    (["--methods", "plaid,dagger"], "unknown method 'dagger'"),
    (["--seeds", "2-1"], "--seeds"),
    (["--workers", "0"], "--workers"),
    (["--address", "auto"], "--address needs --backend ray"),
])
def test_bad_experiment_arguments_fail_before_any_work(tmp_path, tiny_yaml, capsys, argv, match):
    out = tmp_path / "out"
    assert main(["experiment", str(tiny_yaml), "--out", str(out)] + argv) == 2
    assert match in capsys.readouterr().err
    assert not out.exists()


def _plan(capsys, *argv) -> list[dict]:
    assert main(["experiment", *argv, "--plan"]) == 0
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def test_plan_prints_every_stage_of_every_chain_and_writes_nothing(tmp_path, capsys):
    from plaid.experiment.config import load_experiment
    from plaid.experiment.grid import build_grid
    from plaid.experiment.stage import scoring_settings

    out = tmp_path / "out"
    argv = ("quick", "--out", str(out), "--methods", "plaid,tl-only", "--seeds", "0")
    lines = _plan(capsys, *argv)
    assert not out.exists()  # not even experiment.yaml or grid.json
    assert [(x["method"], x["stage"]) for x in lines[:3]] == [
        ("plaid", "rl_flat"), ("plaid", "tl_incline"), ("plaid", "distill_incline")]
    assert len(lines) == 9 + 5  # PLAiD's nine, TL-Only's five (four of them PLAiD's too)
    by = {(x["method"], x["stage"]): x for x in lines}
    assert set(lines[0]) == {"method", "seed", "stage", "key", "state", "steps", "depends"}
    assert by["plaid", "tl_incline"]["key"] == by["tl-only", "tl_incline"]["key"]
    assert by["plaid", "distill_incline"]["depends"] == ["tl_incline", "rl_flat"]
    assert by["tl-only", "tl_steps"]["depends"] == ["tl_incline"]
    assert (by["plaid", "rl_flat"]["steps"], by["plaid", "tl_incline"]["steps"],
            by["plaid", "distill_incline"]["steps"]) == (307200, 65536, 32768)
    assert {x["state"] for x in lines} == {"run"} and all(x["seed"] == 0 for x in lines)
    # a finished rl_flat with every score it needs, a stopped tl_incline, a half-scored tl_steps
    config = load_experiment("quick")
    grid = build_grid(config, out, ["plaid", "tl-only"], [0])
    jobs = {j.stage.name: j for j in grid.jobs}
    settings = scoring_settings(config.evaluation)
    for name, tasks in (("rl_flat", jobs["rl_flat"].eval_tasks), ("tl_steps", ())):
        jobs[name].dir.mkdir(parents=True)
        scores = {t: {"success": 1.0, "episodes": 8, "scoring": settings} for t in tasks}
        (jobs[name].dir / "result.json").write_text(json.dumps({"scores": scores}))
    (jobs["tl_incline"].dir / "checkpoints").mkdir(parents=True)
    (jobs["tl_incline"].dir / "checkpoints" / "latest.pt").write_bytes(b"")
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    states = {(x["method"], x["stage"]): x["state"] for x in _plan(capsys, *argv)}
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    assert states["plaid", "rl_flat"] == states["tl-only", "rl_flat"] == "done"
    assert states["plaid", "tl_incline"] == states["tl-only", "tl_incline"] == "resume"
    assert states["plaid", "tl_steps"] == "run"  # finished, its scores missing
    assert [s for k, s in states.items() if k[1] not in ("rl_flat", "tl_incline")] == \
        ["run"] * 10


def test_plan_of_the_plaid_preset_prints_its_nine_stages(tmp_path, capsys):
    lines = _plan(capsys, "src/plaid/configs/plaid.yaml", "--out", str(tmp_path / "out"))
    assert [x["stage"] for x in lines] == [
        "rl_flat", "tl_incline", "distill_incline", "tl_steps", "distill_steps", "tl_slopes",
        "distill_slopes", "tl_gaps", "distill_gaps"]
    assert {x["method"] for x in lines} == {"plaid"} and not (tmp_path / "out").exists()


def test_a_bad_config_file_names_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tasks: [flat]\ntrain: {num_envz: 4}\n")
    assert main(["experiment", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "num_envz" in err and "did you mean 'num_envs'" in err


def test_run_learns_the_curriculum_and_ends_with_a_json_summary(tmp_path, capsys):
    preset = tmp_path / "tiny.yaml"
    preset.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "out"
    assert main(["run", "--preset", str(preset), "--out", str(out), "--no-progress"]) == 0
    summary = last_json(capsys)
    assert set(summary) >= {"minutes", "scores", "average", "forgetting", "mixed", "report"}
    assert set(summary["scores"]) == {"flat", "incline"}
    assert summary["average"] == pytest.approx(
        (summary["scores"]["flat"] + summary["scores"]["incline"]) / 2, abs=1e-4)
    manifest = json.loads((out / "grid.json").read_text())
    final = read_result(out / manifest["chains"]["plaid"]["0"][-1]["dir"])
    assert summary["scores"]["flat"] == pytest.approx(final["scores"]["flat"]["score"], abs=1e-4)
    assert summary["mixed"] == pytest.approx(final["scores"]["mixed"]["score"], abs=1e-4)
    # the locomotion measures beside the paper's, the final policy on final_episodes
    assert set(summary) >= {"success", "distance", "success_average"}
    assert set(summary["success"]) == set(summary["distance"]) == {"flat", "incline", "mixed"}
    for task in ("flat", "incline", "mixed"):
        got = final["scores"][task]
        assert got["episodes"] == TINY["evaluation"]["final_episodes"]
        assert summary["success"][task] == pytest.approx(got["success"], abs=1e-4)
        assert summary["distance"][task] == pytest.approx(got["distance"], abs=1e-4)
    assert summary["success_average"] == pytest.approx(
        (summary["success"]["flat"] + summary["success"]["incline"]) / 2, abs=1e-4)
    first = read_result(out / manifest["chains"]["plaid"]["0"][0]["dir"])
    assert first["scores"]["flat"]["episodes"] == TINY["evaluation"]["episodes"]
    report = out / "report"
    assert summary["report"] == str(report / "report.md")
    for name in ("report.md", "report.html", "final_mixed.gif", "final_mixed_strip.png"):
        assert (report / name).is_file(), name
    assert "final_mixed" in (report / "report.md").read_text()
    # `plaid report` writes the same report again, anywhere
    assert main(["report", str(out), "--dest", str(tmp_path / "copy")]) == 0
    assert (tmp_path / "copy" / "report.html").is_file()


def test_add_skill_extends_a_finished_plaid_run_with_a_registered_terrain(tmp_path, tiny_yaml,
                                                                          capsys):
    out = tmp_path / "out"
    assert main(["experiment", str(tiny_yaml), "--out", str(out), "--methods", "plaid,tl-only",
                 "--no-progress"]) == 0
    capsys.readouterr()
    register_terrain("pavement", lambda rng, x, cfg: 0.0 * x, FlatConfig)
    settings = tmp_path / "pavement.yaml"
    settings.write_text("eval_every: 64\nppo: {lr: 0.0002}\n")
    try:
        assert main(["add-skill", str(out), "--task", "pavement", "--no-progress",
                     "--config", str(settings), "--set", "ppo.lr=0.0003",
                     "--set", "env.training.stall_seconds=2.0"]) == 0
        captured = capsys.readouterr()
        summary, err = json.loads(captured.out.strip().splitlines()[-1]), captured.err
        assert summary["task"] == "pavement"
        # the new stage trained with the settings (--set over --config), recorded in its
        # config, the experiment's and its key
        tl = out / next(s["dir"] for s in json.loads((out / "grid.json").read_text())[
            "chains"]["plaid"]["0"] if s["name"] == "tl_pavement")
        trained = yaml.safe_load((tl / "config.yaml").read_text())
        assert trained["ppo"]["lr"] == 0.0003 and trained["eval_every"] == 64
        assert trained["env"]["training"]["stall_seconds"] == 2.0
        assert yaml.safe_load((out / "experiment.yaml").read_text())["stages"][
            "tl_pavement"] == {"eval_every": 64, "ppo.lr": 0.0003,
                               "env.training.stall_seconds": 2.0}
        # success, distance and falls after and before, per seed, and the new skill's expert
        seed = summary["seeds"]["0"]
        assert set(seed["after"]) == {"flat", "pavement", "mixed"}
        assert set(seed["before"]) == {"flat", "mixed"} and set(seed["success_change"]) == {"flat"}
        assert set(seed["after"]["pavement"]) == {"success", "distance", "fall_rate", "score"}
        assert seed["success_change"]["flat"] == pytest.approx(
            seed["after"]["flat"]["success"] - seed["before"]["flat"]["success"], abs=1e-4)
        assert set(seed["expert"]) == {"success", "distance", "fall_rate", "score"}
        # TL-Only's chain leaves the report, and says so; the report it was in is kept
        assert summary["left_out"] == ["tl-only seed 0"] and "tl-only seed 0" in err
        assert summary["before"] == {"grid": str(out / "grid-before-pavement.json"),
                                     "report": str(out / "report-before-pavement")}
        assert "tl-only" in (out / "report-before-pavement" / "report.md").read_text()
        assert json.loads((out / "grid-before-pavement.json").read_text())["methods"] == [
            "plaid", "tl-only"]
        assert set(summary["change_of_old_skills"]["0"]) == {"flat"}
        manifest = json.loads((out / "grid.json").read_text())
        assert manifest["tasks"] == ["flat", "pavement"]
        assert [s["name"] for s in manifest["chains"]["plaid"]["0"]] == [
            "rl_flat", "tl_pavement", "distill_pavement"]
        assert (out / "grid-before-pavement.json").is_file()
        # the first stage was not retrained, only scored on the new task
        first = read_result(out / manifest["chains"]["plaid"]["0"][0]["dir"])
        assert set(first["scores"]) == {"flat", "pavement", "mixed"}
        assert main(["add-skill", str(out), "--task", "flat"]) == 2
        assert "already learned" in capsys.readouterr().err
    finally:
        TERRAINS.pop("pavement")


def test_a_terrain_the_workers_cannot_receive_fails_before_any_work(tmp_path, capsys):
    register_terrain("doodle", lambda rng, x, cfg: 0.0 * x, FlatConfig)
    try:
        path = tmp_path / "doodle.yaml"
        path.write_text(yaml.safe_dump(dict(TINY, tasks=["flat", "doodle"])))
        out = tmp_path / "out"
        assert main(["experiment", str(path), "--out", str(out), "--methods", "tl-only",
                     "--workers", "2", "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("plaid experiment: error: terrain 'doodle'")
        assert "'plaid.terrains' entry point" in err and not out.exists()
    finally:
        TERRAINS.pop("doodle")


def test_add_skill_needs_an_experiment(tmp_path, capsys):
    assert main(["add-skill", str(tmp_path), "--task", "steps"]) == 2
    assert "not an experiment directory" in capsys.readouterr().err
    assert main(["add-skill", str(tmp_path), "--task", "steps", "--set", "lr"]) == 2
    assert "--set 'lr' must look like field.path=value" in capsys.readouterr().err
    (tmp_path / "list.yaml").write_text("[1, 2]\n")
    assert main(["add-skill", str(tmp_path), "--task", "steps", "--config",
                 str(tmp_path / "list.yaml")]) == 2
    assert "expected a mapping of training-config fields" in capsys.readouterr().err


def test_the_new_skills_distillation_is_the_last_distillations_recipe():
    from plaid.experiment.add_skill import addition_config
    from plaid.experiment.config import load_experiment

    register_terrain("pavement", lambda rng, x, cfg: 0.0 * x, FlatConfig)
    try:
        config = load_experiment("plaid")
        new = addition_config(config, "pavement", {"total_steps": 123})
    finally:
        TERRAINS.pop("pavement")
    assert new.tasks == config.tasks + ("pavement",) and new.methods == ("plaid",)
    assert new.stages["distill_pavement"] == config.stages["distill_gaps"]
    assert new.stages["distill_pavement"]["distill.epochs"] == 10
    assert new.stages["tl_pavement"] == {"total_steps": 123}
    # every stage before keeps its overrides, and so its key
    assert {k: v for k, v in new.stages.items() if not k.endswith("pavement")} == config.stages


def test_a_changed_config_in_an_experiment_directory_is_refused_and_names_the_fields(
        tmp_path, capsys):
    from plaid.experiment.grid import build_grid
    from plaid.experiment.manifest import write_manifest

    from .test_grid import tiny

    out = tmp_path / "out"
    write_manifest(build_grid(tiny(), out, ["plaid"], [0]))  # an experiment, before any stage
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(dict(TINY, first={"steps": 4 * 16 * 3})))
    for command in (["experiment", str(changed)], ["run", "--preset", str(changed)]):
        assert main(command + ["--out", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "first.steps" in err
        assert "--extend" in err and "--replace" in err
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing rewritten
        assert not (out / "stages").exists()
    # other methods and seeds are the same experiment, extended: no refusal before work
    from plaid.experiment.directory import check_directory

    assert check_directory(build_grid(tiny(), out, ["tl-only"], [1])) == []


def test_replace_lists_the_stages_no_chain_uses_any_more(tmp_path):
    from plaid.experiment.directory import check_directory
    from plaid.experiment.grid import build_grid
    from plaid.experiment.manifest import write_manifest

    from .test_grid import tiny

    out = tmp_path / "out"
    old = build_grid(tiny(), out, ["plaid"], [0])
    write_manifest(old)
    for job in old.jobs:  # as if each stage had run
        job.dir.mkdir(parents=True)
    new = build_grid(tiny(first={"steps": 4 * 16 * 3}), out, ["plaid"], [0])
    with pytest.raises(ValueError, match="first.steps"):
        check_directory(new)
    # rl_flat changed, so every stage after it changed too: all the old ones are orphaned
    assert check_directory(new, "replace") == sorted(j.dir.name for j in old.jobs)
    with pytest.raises(ValueError, match="already holds plaid seed 0 with another config"):
        check_directory(new, "extend")  # it would replace the chain: --replace says so
    write_manifest(new, "replace")
    manifest = json.loads((out / "grid.json").read_text())
    assert [s["dir"] for s in manifest["chains"]["plaid"]["0"]] == [
        f"stages/{j.dir.name}" for j in new.chains["plaid"][0]]
    assert all(j.dir.is_dir() for j in old.jobs)  # nothing deleted


def test_an_experiment_run_where_auto_meant_bfloat16_is_refused_on_a_float32_cpu(tmp_path,
                                                                                  monkeypatch):
    # the directory records the dtype that `auto` meant when its stages were planned; on a
    # CPU where it means the other, the same config is refused before any work, naming it
    from plaid.algos import base
    from plaid.experiment.directory import check_directory
    from plaid.experiment.grid import build_grid
    from plaid.experiment.manifest import write_manifest

    from .test_grid import tiny

    out = tmp_path / "out"
    config = tiny(train={**TINY["train"], "ppo": {**TINY["train"]["ppo"], "update_dtype": "auto"}})
    monkeypatch.setattr(base, "native_bfloat16", lambda: True)
    old = build_grid(config, out, ["plaid"], [0])
    assert {j.config.ppo.update_dtype for j in old.jobs} == {"bfloat16"}
    write_manifest(old)
    assert "update_dtype: bfloat16" in (out / "experiment.yaml").read_text()
    assert check_directory(build_grid(config, out, ["plaid"], [0])) == []  # the same CPU
    monkeypatch.setattr(base, "native_bfloat16", lambda: False)
    with pytest.raises(ValueError, match=r"train\.ppo\.update_dtype differs.*'auto' does not "
                                         r"mean on this CPU"):
        check_directory(build_grid(config, out, ["plaid"], [0]))
