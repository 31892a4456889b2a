"""The plaid command line: `plaid render` and `plaid demo`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plaid.cli import main
from plaid.physics.terrain import TERRAINS


def test_render_writes_animation_and_strip(tmp_path, capsys):
    assert main(["render", "--task", "steps", "--seconds", "1", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["reference_steps.gif", "reference_steps_strip.png"]
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)
    out = capsys.readouterr().out
    assert str(tmp_path / "reference_steps.gif") in out


def test_render_mp4_and_gallery(tmp_path):
    args = ["render", "--task", "gaps", "--seconds", "0.5", "--format", "mp4", "--width", "160",
            "--gallery", "--out", str(tmp_path)]
    assert main(args) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "reference_gaps.mp4", "reference_gaps_strip.png", "terrains.png"]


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
        Path(p).name for p in outputs.values())
    assert any("terrain gallery" in line for line in lines)
