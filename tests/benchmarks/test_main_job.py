"""benchmarks/main_job.py: a finished experiment's minutes, read from its files."""

import json

import pytest

from plaid.outputs import RECORD


@pytest.fixture(scope="module")
def bench(benchmark_script):
    return benchmark_script("main_job")


def _stage(root, name, train, evaluation, score, stopped="learned"):
    d = root / "stages" / f"{name}-s0-0123456789"
    d.mkdir(parents=True)
    result = {"summary": {"steps": 8192, "minutes": train, "eval_minutes": evaluation},
              "score_minutes": score, "total_minutes": train + evaluation + score,
              "stopped": stopped}
    (d / "result.json").write_text(json.dumps(result))
    return {"name": name, "dir": f"stages/{d.name}"}


def test_the_minutes_of_each_part_and_the_share_of_evaluation(bench, tmp_path):
    first = _stage(tmp_path, "rl_flat", 1.0, 0.0, 0.25, stopped="budget")
    second = _stage(tmp_path, "tl_steps", 2.5, 0.5, 0.75)
    # two chains (seeds) share the first stage: it counts once
    (tmp_path / "grid.json").write_text(json.dumps(
        {"chains": {"plaid": {"0": [first, second], "1": [first]}}}))
    rows = bench.stage_times(tmp_path)
    assert [r["stage"] for r in rows] == ["rl_flat", "tl_steps"]
    summary = bench.summarise(rows)
    assert summary["minutes"] == 5.0
    assert summary["stages"] == {"rl_flat": 1.25, "tl_steps": 3.75}
    assert summary["train_minutes"] == 3.5
    assert summary["training_eval_minutes"] == 0.5 and summary["scoring_minutes"] == 1.0
    assert summary["eval_and_scoring_minutes"] == 1.5
    assert summary["eval_and_scoring_share"] == 0.3  # 1.5 of 5.0
    assert summary["stopped"] == {"rl_flat": "budget", "tl_steps": "learned"}


def test_a_stage_not_finished_is_left_out(bench, tmp_path):
    done = _stage(tmp_path, "rl_flat", 1.0, 0.0, 0.25)
    (tmp_path / "stages" / "tl_steps-s0-x").mkdir()
    (tmp_path / "grid.json").write_text(json.dumps(
        {"chains": {"plaid": {"0": [done, {"name": "tl_steps", "dir": "stages/tl_steps-s0-x"}]}}}))
    assert [r["stage"] for r in bench.stage_times(tmp_path)] == ["rl_flat"]


def test_the_plot_is_a_png_of_a_bar_per_stage(bench, tmp_path):
    import matplotlib.image

    rows = [{"stage": "rl_flat", "train_minutes": 1.0, "eval_minutes": 0.0, "score_minutes": 0.25,
             "total_minutes": 1.25, "stopped": "budget"},
            {"stage": "tl_steps", "train_minutes": 2.5, "eval_minutes": 0.5, "score_minutes": 0.75,
             "total_minutes": 3.75, "stopped": "learned"}]
    path = bench.plot_minutes(rows, tmp_path / "img" / "minutes.png")
    assert path == tmp_path / "img" / "minutes.png"
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] == 800  # 8 in at 100 dpi
    assert sorted(p.name for p in path.parent.iterdir()) == [RECORD, "minutes.png"]  # no temp


def test_the_command_draws_the_plot_and_refuses_other_formats(bench, tmp_path):
    import subprocess
    import sys

    done = _stage(tmp_path, "rl_flat", 1.0, 0.0, 0.25)
    (tmp_path / "grid.json").write_text(json.dumps({"chains": {"plaid": {"0": [done]}}}))
    script = str(bench.__file__)
    out = subprocess.run([sys.executable, script, "--out", str(tmp_path), "--plot",
                          str(tmp_path / "m.png"), "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["plot"] == str(tmp_path / "m.png")
    assert (tmp_path / "m.png").stat().st_size > 0
    bad = subprocess.run([sys.executable, script, "--out", str(tmp_path), "--plot",
                          str(tmp_path / "m.svg")], capture_output=True, text=True)
    assert bad.returncode == 2 and "--plot must name a .png file" in bad.stderr
