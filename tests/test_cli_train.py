"""The plaid command line for trained policies: `plaid train`, `plaid eval`, `plaid render RUN`."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from plaid.cli import main
from plaid.outputs import RECORD

TINY_SETS = [
    "--set", "num_envs=4", "--set", "ppo.num_steps=16", "--set", "ppo.epochs=1",
    "--set", "ppo.minibatch_size=64", "--set", "net.hidden=[32,32]", "--set", "eval_every=0",
    "--set", "eval_episodes=2", "--set", "eval_seconds=0.5", "--set", "torch_threads=1",
    "--set", "physics_threads=1",
]
STEPS = 4 * 16 * 2


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "run"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = main(["train", "--out", str(out), "--steps", str(STEPS), *TINY_SETS,
                   "--no-progress"])
    return out, rc, stdout.getvalue(), stderr.getvalue()


def test_train_returns_0_and_ends_with_a_json_summary(run):
    out, rc, stdout, _ = run
    assert rc == 0
    lines = stdout.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary["steps"] == STEPS and summary["updates"] == 2
    assert summary["task"] == "flat" and summary["algo"] == "ppo"
    assert 0 <= summary["score"] <= 1 and 0 <= summary["fall_rate"] <= 1
    assert summary["run"] == str(out)
    assert (out / "checkpoints" / "latest.pt").is_file()
    assert (out / "checkpoints" / "best.pt").is_file()
    for name in ("config.yaml", "progress.csv", "eval.csv"):
        assert (out / name).is_file(), name


def test_eval_prints_one_json_line(run, capsys):
    out = run[0]
    assert main(["eval", str(out), "--episodes", "2", "--seconds", "0.5", "--json"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert len(lines) == 1
    result = json.loads(lines[0])
    for key in ("score", "fall_rate", "distance", "speed"):
        assert isinstance(result[key], float), key
    assert 0 <= result["score"] <= 1 and 0 <= result["fall_rate"] <= 1
    assert result["episodes"] == 2 and result["seconds"] == pytest.approx(0.5)
    assert result["task"] == "flat"
    assert captured.err == ""  # --json: nothing but the line


def test_eval_is_reproducible_and_matches_the_trainers_final_evaluation(run, capsys):
    out, _, stdout, _ = run
    summary = json.loads(stdout.strip().splitlines()[-1])
    # the trainer's final evaluation: 2 episodes of 0.5 s on the eval seed 1000, best == latest
    for _ in range(2):
        assert main(["eval", str(out), "--episodes", "2", "--seconds", "0.5", "--json",
                     "--which", "latest"]) == 0
        result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        assert result["score"] == pytest.approx(summary["score"], abs=1e-12)


def test_eval_without_json_also_prints_a_readable_line(run, capsys):
    assert main(["eval", str(run[0]), "--episodes", "1", "--seconds", "0.5",
                 "--task", "steps"]) == 0
    captured = capsys.readouterr()
    assert "score" in captured.err and captured.err.startswith("steps")
    assert "success" in captured.err and "falls" in captured.err
    result = json.loads(captured.out.strip().splitlines()[-1])
    assert result["task"] == "steps"
    for key in ("success", "success_ci", "fall_rate", "fall_rate_ci", "distance", "speed"):
        assert key in result


def test_render_run_writes_animation_and_strip(run, tmp_path, capsys):
    dest = tmp_path / "render"
    assert main(["render", str(run[0]), "--seconds", "0.5", "--width", "160",
                 "--out", str(dest)]) == 0
    names = sorted(p.name for p in dest.iterdir() if p.name != RECORD)
    assert names == ["policy_flat.gif", "policy_flat_strip.png"]
    assert all((dest / n).stat().st_size > 500 for n in names)
    assert str(dest / "policy_flat.gif") in capsys.readouterr().out


def test_train_help_lists_the_options(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for flag in ("--out", "--steps", "--set", "--resume", "--init", "--no-progress"):
        assert flag in out


@pytest.mark.parametrize("override, field", [
    ("no_such_field=1", "no_such_field"),
    ("ppo.no_such_field=1", "ppo.no_such_field"),
    ("net.hiden=[8]", "net.hiden"),
])
def test_train_with_an_unknown_set_field_returns_2_naming_it(tmp_path, capsys, override, field):
    out = tmp_path / "bad"
    assert main(["train", "--out", str(out), "--set", override, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert field in err and "unknown field" in err
    assert not out.exists()  # nothing was written


def test_train_with_a_bad_set_value_returns_2(tmp_path, capsys):
    assert main(["train", "--out", str(tmp_path / "x"), "--set", "ppo.gamma=2",
                 "--no-progress"]) == 2
    assert "ppo.gamma" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "x"), "--set", "num_envs", "--no-progress"]) == 2
    assert "num_envs" in capsys.readouterr().err


def test_train_resume_of_a_directory_that_is_not_a_run(tmp_path, capsys):
    assert main(["train", "--out", str(tmp_path / "nothing"), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "config.yaml" in err and str(tmp_path / "nothing") in err


def test_eval_of_a_missing_path_returns_2_with_a_clear_message(tmp_path, capsys):
    missing = tmp_path / "no-such-run"
    assert main(["eval", str(missing), "--episodes", "1", "--seconds", "0.5", "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("plaid eval: error:")
    assert "no checkpoint" in captured.err and str(missing) in captured.err


def test_eval_of_a_run_without_checkpoints_returns_2(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["eval", str(tmp_path / "empty"), "--json"]) == 2
    assert "has no checkpoints" in capsys.readouterr().err


def test_render_of_a_missing_run_returns_2(tmp_path, capsys):
    assert main(["render", str(tmp_path / "gone"), "--out", str(tmp_path / "r")]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


# --- bad inputs: one line on stderr, exit 2, nothing written or lost ---------------------------

def snapshot(path):
    """Every file under ``path`` with its bytes: what a refused command must leave alone."""
    return {p.relative_to(path): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def error_line(capsys, command="train"):
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"plaid {command}: error: "), lines[0]
    return lines[0]


def test_set_accepts_yaml_12_numbers(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), "--steps", "64", *TINY_SETS, "--set", "ppo.lr=1e-4",
                 "--set", "num_envs=2", "--set", "ppo.minibatch_size=32",
                 "--no-progress"]) == 0
    from plaid.config import load_yaml
    from plaid.train.runner import TrainConfig

    assert load_yaml(out / "config.yaml", TrainConfig).ppo.lr == pytest.approx(1e-4)


@pytest.mark.parametrize("override, field", [
    ("env.episode_seconds=.nan", "env.episode_seconds"),
    ("ppo.lr=.inf", "ppo.lr"),
    ("env.episode_seconds=nan", "env.episode_seconds"),
    ("env.episode_seconds=inf", "env.episode_seconds"),
    ("ppo.lr=[1", "ppo.lr"),
])
def test_non_finite_or_malformed_set_values(tmp_path, capsys, override, field):
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), "--set", override, "--no-progress"]) == 2
    assert field in error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("text, match", [
    ("ppo: {lr: [1}\n", "not valid YAML"),
    ("ppo:\n  lr: 1\n  lr: 2\n", "duplicate key"),
    ("env: {episode_seconds: .nan}\n", "env.episode_seconds: expected a finite number"),
    ("- 1\n", "expected a mapping"),
])
def test_bad_config_files(tmp_path, capsys, text, match):
    config = tmp_path / "bad.yaml"
    config.write_text(text)
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), "--config", str(config), "--no-progress"]) == 2
    line = error_line(capsys)
    assert match in line and str(config) in line
    assert not out.exists()


def test_a_config_file_with_yaml_12_numbers(tmp_path, capsys):
    config = tmp_path / "run.yaml"
    config.write_text("ppo: {lr: 1e-4}\nenv: {episode_seconds: 1.0e+1}\n")
    out = tmp_path / "run"
    # an unknown --set stops it before any work; the file itself was read without complaint
    assert main(["train", "--out", str(out), "--config", str(config), "--set", "nope=1",
                 "--no-progress"]) == 2
    assert "unknown field 'nope'" in error_line(capsys)


def test_a_missing_config_file(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), "--config", str(tmp_path / "none.yaml")]) == 2
    assert "cannot read it" in error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0", "soon"])
def test_minutes_must_be_finite_and_positive(tmp_path, capsys, value):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exc:
        main(["train", "--out", str(out), "--minutes", value])
    assert exc.value.code == 2
    assert "--minutes" in error_line(capsys)
    assert not out.exists()


def test_out_is_a_file(tmp_path, capsys):
    path = tmp_path / "file.txt"
    path.write_text("keep me")
    for out in (path, path / "sub"):
        with pytest.raises(SystemExit) as exc:
            main(["train", "--out", str(out), "--no-progress"])
        assert exc.value.code == 2
        assert "is a file, not a directory" in error_line(capsys)
    assert path.read_text() == "keep me" and sorted(tmp_path.iterdir()) == [path]


def test_out_is_not_writable(unwritable_dir, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--out", str(unwritable_dir / "run"), "--no-progress"])
    assert exc.value.code == 2
    assert "cannot write in" in error_line(capsys)
    assert not (unwritable_dir / "run").exists()


def _bad_checkpoint(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")
    return path


def test_an_empty_checkpoint_is_a_clear_error_everywhere(tmp_path, capsys):
    empty = _bad_checkpoint(tmp_path / "empty.pt")
    assert main(["eval", str(empty), "--json"]) == 2
    assert "is empty" in error_line(capsys, "eval")
    assert main(["render", str(empty), "--out", str(tmp_path / "r")]) == 2
    assert "is empty" in error_line(capsys, "render")
    out = tmp_path / "run"
    assert main(["train", "--out", str(out), "--init", str(empty), "--no-progress"]) == 2
    assert "is empty" in error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.pt"]


def test_resume_with_an_empty_latest_checkpoint(run, tmp_path, capsys):
    out = tmp_path / "run"
    (out / "checkpoints").mkdir(parents=True)
    (out / "config.yaml").write_bytes((run[0] / "config.yaml").read_bytes())
    _bad_checkpoint(out / "checkpoints" / "latest.pt")
    before = snapshot(out)
    assert main(["train", "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "latest.pt is empty" in error_line(capsys)
    assert snapshot(out) == before


# --- an existing run: --resume or --force, never overwritten -----------------------------------

def test_training_into_a_run_without_resume_or_force_refuses(run, capsys):
    out = run[0]
    before = snapshot(out)
    assert main(["train", "--out", str(out), "--steps", str(STEPS), *TINY_SETS,
                 "--no-progress"]) == 2
    line = error_line(capsys)
    assert "already holds a run" in line and "--resume" in line and "--force" in line
    assert snapshot(out) == before


def test_a_directory_with_only_a_config_counts_as_a_run(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.yaml").write_text("task: flat\n")
    assert main(["train", "--out", str(out), "--no-progress"]) == 2
    assert "already holds a run (config.yaml)" in error_line(capsys)
    assert (out / "config.yaml").read_text() == "task: flat\n"


def test_force_moves_the_old_run_aside(run, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.yaml").write_bytes((run[0] / "config.yaml").read_bytes())
    (out / "checkpoints").mkdir()
    (out / "checkpoints" / "latest.pt").write_bytes((run[0] / "checkpoints/latest.pt").read_bytes())
    (out / "notes.txt").write_text("mine")
    before = snapshot(out)
    assert main(["train", "--out", str(out), "--steps", "64", *TINY_SETS, "--set", "num_envs=2",
                 "--set", "ppo.minibatch_size=32", "--force", "--no-progress"]) == 0
    stdout = capsys.readouterr().out
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("run.old-")]
    assert len(aside) == 1 and str(aside[0]) in stdout
    assert snapshot(aside[0]) == before  # every file of the old run, untouched
    assert (out / "checkpoints" / "latest.pt").is_file() and not (out / "notes.txt").exists()
    assert json.loads(stdout.strip().splitlines()[-1])["steps"] == 64
    # a second --force keeps both old runs
    assert main(["train", "--out", str(out), "--steps", "64", *TINY_SETS, "--set", "num_envs=2",
                 "--set", "ppo.minibatch_size=32", "--force", "--no-progress"]) == 0
    assert len([p for p in tmp_path.iterdir() if p.name.startswith("run.old-")]) == 2


def test_force_with_a_bad_init_moves_nothing(run, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.yaml").write_bytes((run[0] / "config.yaml").read_bytes())
    assert main(["train", "--out", str(out), "--force", "--init", str(tmp_path / "gone"),
                 "--no-progress"]) == 2
    assert "no checkpoint" in error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_force_and_resume_exclude_each_other(run, capsys):
    assert main(["train", "--out", str(run[0]), "--force", "--resume", "--no-progress"]) == 2
    assert "exclude each other" in error_line(capsys)


@pytest.mark.parametrize("extra, field", [
    (["--set", "ppo.lr=1e-4"], "ppo.lr"),
    (["--seed", "7"], "seed"),
    (["--config", "OTHER"], "num_envs"),
])
def test_resume_refuses_a_different_config(run, tmp_path, capsys, extra, field):
    out = run[0]
    other = tmp_path / "other.yaml"
    other.write_text("num_envs: 8\n")
    extra = [str(other) if a == "OTHER" else a for a in extra]
    before = snapshot(out)
    assert main(["train", "--out", str(out), "--resume", *extra, "--no-progress"]) == 2
    line = error_line(capsys)
    assert "--resume" in line and field in line and extra[0] in line
    assert snapshot(out) == before


def test_resume_accepts_the_runs_own_config_and_runtime_fields(run, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("config.yaml", "checkpoints", "progress.csv", "eval.csv"):
        src = run[0] / name
        if src.is_dir():
            (out / name).mkdir()
            for f in src.iterdir():
                (out / name / f.name).write_bytes(f.read_bytes())
        else:
            (out / name).write_bytes(src.read_bytes())
    own = tmp_path / "own.yaml"
    own.write_bytes((out / "config.yaml").read_bytes())
    # the same budget: nothing left to train, but the config is accepted and the run resumed
    assert main(["train", "--out", str(out), "--resume", "--config", str(own), "--steps",
                 str(STEPS), "--set", "physics_threads=1", "--no-progress"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["steps"] == STEPS


def test_terrain_params_are_checked_against_the_task_given(tmp_path, capsys):
    out = tmp_path / "run"
    # the incline's own fields are accepted with --task incline (not checked against flat)...
    assert main(["train", "--task", "incline", "--out", str(out), "--steps", "64",
                 "--set", "num_envs=4", "--set", "ppo.num_steps=16", "--set", "eval_every=0",
                 "--set", "eval_episodes=1", "--set", "eval_seconds=0.5",
                 "--set", "env.terrain_params={angle_deg: [10, 12]}", "--no-progress"]) == 0
    # ...and a downhill incline that cannot fit the height field fails before any work
    bad = tmp_path / "bad"
    assert main(["train", "--task", "incline", "--out", str(bad), "--set",
                 "env.terrain_params={downhill_probability: 1.0}", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "z_min" in err and not bad.exists()


def test_eval_terrain_overrides_reach_the_terrain_and_the_report(run, capsys):
    from plaid.cli import eval_env_config
    from plaid.envs.config import EnvConfig
    from plaid.train.evaluate import Evaluator

    # a 0-degree incline is level ground in every episode; the paper's is not
    level = eval_env_config(EnvConfig(), "incline", ["angle_deg=[0, 0]"])
    assert level.terrain == "incline" and level.terrain_params == {"angle_deg": [0, 0]}
    for config, flat in ((level, True), (EnvConfig(), False)):
        env = Evaluator(config, "incline", episodes=2, seconds=0.5).env
        env.reset(seed=0)
        assert all((p.heights == 0).all() for p in env.profiles) == flat
    assert eval_env_config(level, "incline") is level  # no --terrain: the run's own
    args = [str(run[0]), "--episodes", "1", "--seconds", "0.5", "--json", "--task", "incline"]
    assert main(["eval", *args, "--terrain", "angle_deg=[0, 0]"]) == 0
    assert json.loads(capsys.readouterr().out)["terrain_params"] == {"angle_deg": [0, 0]}
    assert main(["eval", *args]) == 0
    assert "terrain_params" not in json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("terrain, match", [
    ("ramp_length=[5, 1]", "incline.ramp_length"),
    ("angle=3", "angle_deg"),
    ("ramp_length", "field=value"),
])
def test_eval_bad_terrain_field_is_a_clear_error(run, capsys, terrain, match):
    assert main(["eval", str(run[0]), "--task", "incline", "--terrain", terrain, "--json"]) == 2
    assert match in capsys.readouterr().err
