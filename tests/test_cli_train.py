"""The plaid command line for trained policies: `plaid train`, `plaid eval`, `plaid render RUN`."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from plaid.cli import main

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
    assert "score" in captured.err and captured.err.startswith("steps:")
    assert json.loads(captured.out.strip().splitlines()[-1])["task"] == "steps"


def test_render_run_writes_animation_and_strip(run, tmp_path, capsys):
    dest = tmp_path / "render"
    assert main(["render", str(run[0]), "--seconds", "0.5", "--width", "160",
                 "--out", str(dest)]) == 0
    names = sorted(p.name for p in dest.iterdir())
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
