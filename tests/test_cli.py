"""The plaid command line: `plaid render` and `plaid demo`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plaid.cli import main
from plaid.io import set_aside
from plaid.outputs import RECORD
from plaid.physics.terrain import TERRAINS


def test_render_writes_animation_and_strip(tmp_path, capsys):
    assert main(["render", "--task", "steps", "--seconds", "1", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [RECORD, "reference_steps.gif", "reference_steps_strip.png"]
    assert all((tmp_path / n).stat().st_size > 1000 for n in names[1:])
    out = capsys.readouterr().out
    assert str(tmp_path / "reference_steps.gif") in out


def test_render_mp4_and_gallery(tmp_path):
    args = ["render", "--task", "gaps", "--seconds", "0.5", "--format", "mp4", "--width", "160",
            "--gallery", "--out", str(tmp_path)]
    assert main(args) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        RECORD, "reference_gaps.mp4", "reference_gaps_strip.png", "terrains.png"]


def test_unknown_task_names_the_allowed_ones(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["render", "--task", "lava", "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "lava" in err
    for name in TERRAINS:
        assert name in err
    assert list(tmp_path.iterdir()) == []


def test_unknown_format_names_the_allowed_ones(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["render", "--format", "avi", "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "gif" in err and "mp4" in err


@pytest.mark.parametrize("value", ["0", "-1", "abc"])
def test_bad_seconds(value, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["render", "--seconds", value])
    assert exc.value.code == 2
    assert "--seconds" in capsys.readouterr().err


def test_rendering_a_missing_run_is_a_clear_error(tmp_path, capsys):
    assert main(["render", "runs/some-run", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "runs/some-run" in err
    assert not tmp_path.exists() or list(tmp_path.iterdir()) == []


def test_no_command_is_an_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "COMMAND" in capsys.readouterr().err  # argparse names the missing command


def test_demo_writes_the_gallery_and_the_reference_walks(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--train-steps", "0"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert set(summary) == {"outputs", "minutes"}
    assert summary["minutes"] < 1.0
    outputs = summary["outputs"]
    assert set(outputs) == {"gallery", "animation_flat", "strip_flat", "animation_mixed",
                            "strip_mixed"}
    for path in outputs.values():
        assert Path(path).is_file() and Path(path).parent == tmp_path
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [RECORD, *(Path(p).name for p in outputs.values())])
    assert main(["demo", "--out", str(tmp_path), "--train-steps", "0"]) == 0  # its own files
    assert any("terrain gallery" in line for line in lines)


def test_a_second_demo_moves_the_first_demos_run_aside(tmp_path):
    run = tmp_path / "flat_run"
    assert set_aside(run) is None  # nothing there yet
    (run / "tb").mkdir(parents=True)
    (run / "config.yaml").write_text("seed: 0\n")
    aside = set_aside(run)
    assert not run.exists() and aside.parent == tmp_path
    assert aside.name.startswith("flat_run.old-") and (aside / "config.yaml").is_file()
    run.mkdir()
    (run / "notes.txt").write_text("not a run")
    assert set_aside(run) is None and (run / "notes.txt").is_file()


# --- conventions ---------------------------------------------------------------------------------

def test_version_comes_from_the_package_metadata(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"plaid {version('plaid')}"


def test_python_dash_m_plaid_is_the_plaid_command():
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "plaid", "list", "methods"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    from plaid.experiment.config import METHODS

    assert done.stdout.split() == list(METHODS)


@pytest.mark.parametrize("what", ["terrains", "presets", "methods"])
def test_list(what, capsys):
    from plaid.experiment.config import METHODS, presets
    from plaid.physics.terrain import terrain_names

    expected = {"terrains": terrain_names(), "presets": presets(), "methods": METHODS}[what]
    assert main(["list", what]) == 0
    assert capsys.readouterr().out.split() == list(expected)
    assert {"flat", "mixed"} <= set(terrain_names()) and "plaid" in presets()


def _all_parsers(parser):
    import argparse

    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _all_parsers(sub)


def test_every_option_has_help():
    from plaid.cli import build_parser

    missing = [f"{p.prog} {a.option_strings[0]}" for p in _all_parsers(build_parser())
               for a in p._actions if a.option_strings and not a.help]
    assert missing == []


def test_no_progress_means_the_same_everywhere():
    from plaid.cli import build_parser

    helps = {a.help for p in _all_parsers(build_parser()) for a in p._actions
             if "--no-progress" in a.option_strings}
    assert len(helps) == 1


def test_an_argparse_error_is_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["render", "--seconds", "nan"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("plaid render: error: argument --seconds")


@pytest.mark.parametrize("argv", [
    ["eval", "RUN", "--seconds", "inf"],
    ["eval", "RUN", "--episodes", "0"],
    ["render", "--seconds=-inf"],
])
def test_float_flags_must_be_finite_and_positive(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "must be" in capsys.readouterr().err


# --- --out: an existing file or an unwritable place, before any work ----------------------------

def _out_commands(tmp_path):
    tiny = tmp_path / "tiny.yaml"
    tiny.write_text("tasks: [flat]\n")
    return {
        "train": ["train", "--no-progress", "--out"],
        "experiment": ["experiment", str(tiny), "--no-progress", "--out"],
        "run": ["run", "--preset", str(tiny), "--no-progress", "--out"],
        "render": ["render", "--out"],
        "demo": ["demo", "--train-steps", "0", "--out"],
    }


@pytest.mark.parametrize("command", ["train", "experiment", "run", "render", "demo"])
def test_out_that_is_a_file(tmp_path, capsys, command):
    argv = _out_commands(tmp_path)[command]
    path = tmp_path / "a-file"
    path.write_text("keep")
    before = sorted(tmp_path.iterdir())
    for out in (path, path / "below"):
        with pytest.raises(SystemExit) as exc:
            main(argv + [str(out)])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"plaid {command}: error: argument --out")
        assert "is a file, not a directory" in err[0]
    assert sorted(tmp_path.iterdir()) == before and path.read_text() == "keep"


@pytest.mark.parametrize("command", ["train", "experiment", "run", "render", "demo"])
def test_out_that_cannot_be_written(tmp_path, unwritable_dir, capsys, command):
    argv = _out_commands(tmp_path)[command]
    with pytest.raises(SystemExit) as exc:
        main(argv + [str(unwritable_dir / "out")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot write in" in err[0]
    assert not (unwritable_dir / "out").exists()


# --- malformed experiment files --------------------------------------------------------------

@pytest.mark.parametrize("text, match", [
    ("tasks: [flat\n", "not valid YAML"),
    ("tasks: [flat]\ntasks: [steps]\n", "duplicate key"),
    ("tasks: [flat]\nfirst: {minutes: .nan}\n", "first.minutes: expected a finite number"),
    ("tasks: [flat]\nstages: {rl_flat: {ppo.lr: .inf}}\n", "stages.rl_flat.ppo.lr: expected a finite"),
])
@pytest.mark.parametrize("command", ["experiment", "run"])
def test_a_malformed_experiment_file(tmp_path, capsys, text, match, command):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    out = tmp_path / "out"
    argv = ["experiment", str(bad)] if command == "experiment" else ["run", "--preset", str(bad)]
    assert main(argv + ["--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"plaid {command}: error: ")
    assert match in err[0] and "bad.yaml" in err[0]
    assert not out.exists()


def test_a_stopped_command_exits_as_a_shell_says_its_signal():
    import signal

    from plaid.cli import signal_exit_code
    from plaid.train.runner import Interrupted

    assert signal_exit_code(KeyboardInterrupt()) == 130  # Ctrl-C
    assert signal_exit_code(KeyboardInterrupt("SIGTERM")) == 128 + signal.SIGTERM == 143
    assert signal_exit_code(Interrupted("SIGTERM", 64, Path("run"))) == 143
    assert signal_exit_code(Interrupted("SIGINT", 64, Path("run"))) == 130
    assert signal_exit_code(KeyboardInterrupt("SIGNOPE")) == 130
    assert signal_exit_code(KeyboardInterrupt(5)) == 130
