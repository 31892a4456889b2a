"""The experiment report, on small hand-written experiment directories."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from plaid.experiment import report
from plaid.experiment.paper import TABLE1_RELATIVE_CHANGE, TABLE2_FINAL_SCORE
from plaid.experiment.report import (final_scores, forgetting, load_grid, matrix, summary,
                                     write_report)

TASKS = ["flat", "incline"]
EVAL_TASKS = ["flat", "incline", "mixed"]

# Each finished stage's policy scored on flat, incline and mixed, per seed.
SCORES = {
    "rl_flat": {0: (0.90, 0.30, 0.20), 1: (0.80, 0.20, 0.10)},
    "tl_incline": {0: (0.60, 0.70, 0.40), 1: (0.40, 0.60, 0.30)},
    "distill_incline": {0: (0.99, 0.77, 0.50), 1: (0.88, 0.54, 0.40)},
    "multi_incline": {0: (0.85, 0.50, 0.30)},  # seed 1 has started, not finished
}
STAGES = {  # name -> (kind, tasks, new_task)
    "rl_flat": ("rl", ["flat"], "flat"),
    "tl_incline": ("tl", ["incline"], "incline"),
    "distill_incline": ("distill", ["flat", "incline"], None),
    "multi_incline": ("multitask", ["flat", "incline"], "incline"),
    "rl_incline": ("rl", ["incline"], "incline"),  # never started
}
CHAINS = {
    "plaid": ["rl_flat", "tl_incline", "distill_incline"],
    "tl-only": ["rl_flat", "tl_incline"],
    "multitasker": ["rl_flat", "multi_incline"],
    "parallel": ["rl_flat", "rl_incline"],
}


def _dir(name: str, seed: int) -> str:
    return f"stages/{name}-s{seed}-0123456789"


def _entry(name: str, seed: int) -> dict:
    kind, tasks, new_task = STAGES[name]
    return {"name": name, "kind": kind, "tasks": tasks, "new_task": new_task,
            "dir": _dir(name, seed)}


def _write_eval(run: Path, name: str, seed: int) -> None:
    """Three evaluations at 0, 1000 and 2000 steps: the seed's score times 0, 0.5 and 1."""
    _, tasks, _ = STAGES[name]
    final = dict(zip(EVAL_TASKS, SCORES[name].get(seed, (0.5, 0.5, 0.5))))
    columns = ["steps", "minutes", "score", "fall_rate"] + (
        [f"score_{t}" for t in tasks] if len(tasks) > 1 else [])
    lines = [",".join(columns)]
    for frac, steps in ((0.0, 0), (0.5, 1000), (1.0, 2000)):
        per_task = [frac * final[t] for t in tasks]
        row = [steps, steps / 1000, float(np.mean(per_task)), 0.0] + (
            per_task if len(tasks) > 1 else [])
        lines.append(",".join(str(v) for v in row))
    (run / "eval.csv").write_text("\n".join(lines) + "\n")
    (run / "progress.csv").write_text("steps,minutes,reward\n1000,1.0,0.4\n2000,2.0,0.5\n")


def _write_result(run: Path, name: str, seed: int) -> None:
    kind, tasks, new_task = STAGES[name]
    # success in the fixture: 1 where the score is at least 0.6, else 0.2
    scores = {t: {"score": s, "score_std": 0.01, "fall_rate": 0.0, "distance": 100 * s,
                  "speed": s, "success": 1.0 if s >= 0.6 else 0.2}
              for t, s in zip(EVAL_TASKS, SCORES[name][seed])}
    own = float(np.mean([scores[t]["score"] for t in tasks]))
    result = {"stage": name, "kind": kind, "tasks": tasks, "new_task": new_task, "seed": seed,
              "summary": {"steps": 2000, "minutes": 2.0, "eval_minutes": 0.1, "score": own},
              "scores": scores, "wall_minutes": 2.2}
    (run / "result.json").write_text(json.dumps(result))


@pytest.fixture
def out(tmp_path: Path) -> Path:
    """A two-task, two-seed experiment: everything finished but the MultiTasker's seed 1 (started)
    and the Parallel baseline's rl_incline (not started)."""
    seeds = [0, 1]
    grid = {"tasks": TASKS, "eval_tasks": EVAL_TASKS, "methods": list(CHAINS), "seeds": seeds,
            "chains": {m: {str(s): [_entry(n, s) for n in chain] for s in seeds}
                       for m, chain in CHAINS.items()}}
    (tmp_path / "grid.json").write_text(json.dumps(grid))
    for name, per_seed in SCORES.items():
        for seed in seeds:
            run = tmp_path / _dir(name, seed)
            run.mkdir(parents=True)
            _write_eval(run, name, seed)
            if seed in per_seed:
                _write_result(run, name, seed)
    return tmp_path


def test_load_grid_reads_the_chains_and_the_finished_results(out: Path) -> None:
    grid = load_grid(out)
    assert grid.tasks == TASKS and grid.eval_tasks == EVAL_TASKS and grid.seeds == [0, 1]
    stage = grid.chains["plaid"][1][2]
    assert (stage.name, stage.kind, stage.tasks, stage.new_task) == (
        "distill_incline", "distill", ("flat", "incline"), None)
    # a stage shared by every method is one directory and one result
    assert {grid.chains[m][0][0].dir for m in CHAINS} == {_dir("rl_flat", 0)}
    assert len(grid.results) == 7  # 4 stages x 2 seeds, less multi_incline seed 1
    assert grid.result(grid.chains["multitasker"][1][1]) is None
    assert grid.result(grid.chains["parallel"][0][1]) is None


def test_final_scores_are_table_2_over_finished_seeds(out: Path) -> None:
    grid = load_grid(out)
    plaid = final_scores(grid, "plaid")
    assert plaid["flat"] == pytest.approx([0.99, 0.88])
    assert plaid["incline"] == pytest.approx([0.77, 0.54])
    assert plaid["average"] == pytest.approx([0.88, 0.71])
    assert final_scores(grid, "tl-only")["average"] == pytest.approx([0.65, 0.50])
    # the MultiTasker's seed 1 has not finished: left out; Parallel has no finished seed
    multi = final_scores(grid, "multitasker")
    assert multi.keys() == {"flat", "incline", "average"}
    assert (multi["flat"], multi["incline"]) == ([0.85], [0.50])
    assert multi["average"] == pytest.approx([0.675])
    assert final_scores(grid, "parallel") == {"flat": [], "incline": [], "average": []}
    with pytest.raises(ValueError, match="no method 'nope'"):
        final_scores(grid, "nope")


def test_forgetting_is_relative_change_from_the_first_stage_that_learned_the_task(out: Path
                                                                                   ) -> None:
    grid = load_grid(out)
    plaid = forgetting(grid, "plaid")
    # flat's expert is rl_flat; incline's is tl_incline (the distillation has new_task null)
    assert plaid["flat"] == pytest.approx([(0.99 - 0.9) / 0.9, (0.88 - 0.8) / 0.8])
    assert plaid["incline"] == pytest.approx([(0.77 - 0.7) / 0.7, (0.54 - 0.6) / 0.6])
    assert plaid["average"] == pytest.approx([0.1, 0.0])
    # TL-Only forgets flat (negative, as the paper's sign), and its last expert is its final
    tl_only = forgetting(grid, "tl-only")
    assert tl_only["flat"] == pytest.approx([-1 / 3, -0.5])
    assert all(v < 0 for v in tl_only["flat"]) and TABLE1_RELATIVE_CHANGE["tl-only"]["flat"] < 0
    assert tl_only["incline"] == pytest.approx([0.0, 0.0])
    # multi_incline also trains on flat, but flat's expert is the first to learn it: rl_flat
    multi = forgetting(grid, "multitasker")
    assert multi["flat"] == pytest.approx([(0.85 - 0.9) / 0.9])
    assert multi["incline"] == pytest.approx([0.0])


def test_matrix_is_each_stage_on_each_eval_task_mean_over_seeds(out: Path) -> None:
    grid = load_grid(out)
    rows, cols, values = matrix(grid, "plaid")
    assert rows == ["rl_flat", "tl_incline", "distill_incline"] and cols == EVAL_TASKS
    np.testing.assert_allclose(values, [[0.85, 0.25, 0.15], [0.50, 0.65, 0.35],
                                        [0.935, 0.655, 0.45]])
    _, _, multi = matrix(grid, "multitasker")
    np.testing.assert_allclose(multi[1], [0.85, 0.50, 0.30])  # seed 0 alone
    rows, _, parallel = matrix(grid, "parallel")
    assert rows == ["rl_flat", "rl_incline"] and np.isnan(parallel[1]).all()


def test_summary_is_the_headline_numbers(out: Path) -> None:
    grid = load_grid(out)
    s = summary(grid)
    assert s["method"] == "plaid" and s["seeds"] == 2
    assert s["scores"] == pytest.approx({"flat": 0.935, "incline": 0.655})
    assert s["average"] == pytest.approx(0.795)
    assert s["forgetting"] == pytest.approx({"flat": 0.1, "incline": 0.0, "average": 0.05},
                                            abs=1e-4)
    assert s["mixed"] == pytest.approx(0.45)
    # success: distill_incline's flat 1, 1; incline 1, 0.2; mixed 0.2, 0.2
    assert s["success"] == pytest.approx({"flat": 1.0, "incline": 0.6, "mixed": 0.2})
    assert s["success_average"] == pytest.approx(0.8)
    assert s["distance"] == pytest.approx({"flat": 93.5, "incline": 65.5, "mixed": 45.0})
    assert s["fall_rate"] == pytest.approx({"flat": 0.0, "incline": 0.0, "mixed": 0.0})
    # against the experts: rl_flat's flat 1, 1; tl_incline's incline 1, 1 -> 0 and -0.4
    assert s["success_change"] == pytest.approx({"flat": 0.0, "incline": -0.4})
    one = summary(grid, "plaid", seed=1)
    assert one["seeds"] == 1 and one["average"] == pytest.approx(0.71)
    assert one["mixed"] == pytest.approx(0.40)
    missing = summary(grid, "parallel")
    assert missing["seeds"] == 0 and missing["average"] is None and missing["mixed"] is None
    json.dumps(missing)  # the CLI prints it as one JSON line
    with pytest.raises(ValueError, match="no seed 7"):
        summary(grid, seed=7)


def test_figure2_draws_a_shared_stage_once_and_the_distillation_after_it(out: Path) -> None:
    grid = load_grid(out)
    tracks = report._tracks(grid, "incline")
    by_stage = {track[0][1][-1][0].name: methods for track, methods in tracks.items()}
    assert by_stage == {"tl_incline": ["plaid", "tl-only"], "distill_incline": ["plaid"],
                        "multi_incline": ["multitasker"], "rl_incline": ["parallel"]}
    distill = next(t for t in tracks if t[0][1][-1][0].name == "distill_incline")
    curves = report._track_curves(grid, distill)
    # shifted by the 2000 steps of tl_incline, and the column of incline's score
    assert curves[0][0].tolist() == [2000, 3000, 4000]
    assert curves[0][1] == pytest.approx([0.0, 0.385, 0.77])
    multi = next(t for t in tracks if t[0][1][-1][0].name == "multi_incline")
    assert [c[1][-1] for c in report._track_curves(grid, multi)] == pytest.approx([0.5, 0.5])


def test_band_interpolates_onto_a_common_step_grid() -> None:
    a = (np.array([0.0, 10.0]), np.array([0.0, 1.0]))
    b = (np.array([0.0, 5.0]), np.array([0.0, 1.0]))  # stops early
    xs, mean, std = report._band([a, b], points=3)
    assert xs.tolist() == [0.0, 5.0, 10.0]
    assert mean == pytest.approx([0.0, 0.75, 1.0])
    assert std[1] == pytest.approx(np.std([0.5, 1.0], ddof=1)) and math.isnan(std[2])


def test_write_report_writes_markdown_and_a_self_contained_html(out: Path, tmp_path_factory
                                                                ) -> None:
    extra = tmp_path_factory.mktemp("extra") / "walk.png"
    extra.write_bytes(b"\x89PNG\r\n\x1a\n fake")
    report_dir = out / "report"
    report_dir.mkdir()
    gif = report_dir / "final_mixed.gif"
    gif.write_bytes(b"GIF89a fake")  # found in the report directory and given too: shown once
    path = write_report(out, extra_images={"a walk": extra, gif.name: gif})
    assert path == report_dir / "report.md"
    md = path.read_text()
    for name in ("matrix", "figure2_learning", "figure3_distillation", "figure5_tl_only"):
        assert (report_dir / "img" / f"{name}.png").stat().st_size > 1000
        assert f"](img/{name}.png)" in md
    assert "0.935 ± 0.078 (paper 0.891)" in md          # Table 2, PLAiD on flat
    assert "0.795 ± 0.120 (paper 0.698)" in md          # and its average
    assert "+0.100 ± 0.000 (paper +0.054)" in md        # Table 1, PLAiD on flat
    assert "-0.417 ± 0.118 (paper -0.065)" in md        # TL-Only forgets flat
    assert "| multitasker (MultiTasker) | 1/2 | 0.850 (paper 0.844) |" in md
    assert f"| parallel | 0/2 | {report.MISSING} | {report.MISSING} |" in md
    assert "| `multi_incline` | multitask | 1/2 | 0.850 | 0.500 | 0.300 |" in md
    assert "7 of 10 stages finished (1 started, 2 pending)" in md
    assert "| `rl_flat` | 0 | plaid, tl-only, multitasker, parallel | finished |" in md
    assert "| `multi_incline` | 1 | multitasker | started | 2,000 | 2.0 | 0.500 |" in md
    assert "| `rl_incline` | 0 | parallel | pending |" in md
    assert "(final_mixed.gif)" in md and "final_mixed_strip" not in md.split("## Figure 7")[1]

    page = (report_dir / "report.html").read_text()
    sources = re.findall(r'src="([^"]*)"', page)
    assert len(sources) == 6  # four figures, the GIF, the extra image
    assert all(s.startswith("data:image/") for s in sources)
    assert sum(s.startswith("data:image/gif;base64,") for s in sources) == 1
    text = re.sub(r'src="data:[^"]*"', "", page)
    assert "href=" not in text and "<script" not in text and "http" not in text
    tables = sum(line.startswith("|---") for line in md.splitlines())
    # status, success, Tables 2 and 1, behaviour, and a success and a score matrix per method
    assert page.count("<table>") == tables == 5 + 2 * len(CHAINS) and "<h2>Status</h2>" in page
    assert "<code>score_&lt;task&gt;</code>" in page


def test_a_report_of_nothing_finished_is_all_missing(out: Path, tmp_path: Path) -> None:
    for result in out.glob("stages/*/result.json"):
        result.unlink()
    for evals in out.glob("stages/*/eval.csv"):
        evals.unlink()
    md = write_report(out, report_dir=tmp_path / "elsewhere").read_text()
    assert "0 of 10 stages finished" in md
    assert f"| plaid (PLAiD) | 0/2 | {report.MISSING} (paper 0.891) |" in md
    assert "distillation after it): no evaluations yet of a stage that learns a task" in md
    assert "Not rendered yet" in md


def test_extra_images_must_exist_and_be_embeddable(out: Path) -> None:
    with pytest.raises(ValueError, match="no such image"):
        write_report(out, extra_images={"gone": out / "gone.png"})
    (out / "walk.mp4").write_bytes(b"fake")
    with pytest.raises(ValueError, match="cannot embed a .mp4 file"):
        write_report(out, extra_images={"video": out / "walk.mp4"})


@pytest.mark.parametrize("text, message", [
    (None, "grid.json: not found"),
    ("{not json", "cannot read it as JSON"),
    (json.dumps({"tasks": ["flat"]}), "missing 'eval_tasks'"),
    (json.dumps({"tasks": [], "eval_tasks": ["flat"], "methods": ["plaid"], "seeds": [0],
                 "chains": {}}), "'tasks' is empty"),
    (json.dumps({"tasks": ["flat"], "eval_tasks": ["flat"], "methods": ["plaid"], "seeds": [0],
                 "chains": {"plaid": {}}}), r"missing '0'"),
    (json.dumps({"tasks": ["flat"], "eval_tasks": ["flat"], "methods": ["plaid"], "seeds": [0],
                 "chains": {"plaid": {"0": [{"name": "x", "kind": "magic", "tasks": ["flat"],
                                             "new_task": "flat", "dir": "stages/x"}]}}}),
     "unknown stage kind 'magic'"),
])
def test_load_grid_errors_name_the_file(tmp_path: Path, text: str | None, message: str) -> None:
    if text is not None:
        (tmp_path / "grid.json").write_text(text)
    with pytest.raises(ValueError, match=message) as error:
        load_grid(tmp_path)
    assert str(tmp_path / "grid.json") in str(error.value)


def test_paper_tables_have_every_task_and_the_average() -> None:
    for table in (TABLE2_FINAL_SCORE, TABLE1_RELATIVE_CHANGE):
        assert set(table) == {"plaid", "tl-only", "tl-only-distill", "multitasker"}
        for row in table.values():
            assert list(row) == ["flat", "incline", "steps", "slopes", "gaps", "average"]
    assert TABLE2_FINAL_SCORE["plaid"]["average"] == 0.698
    assert TABLE1_RELATIVE_CHANGE["tl-only"]["average"] == -0.147


def test_the_report_says_how_far_each_final_policy_walked(out: Path) -> None:
    text = write_report(out).read_text()
    section = text.split("## What the final policy does")[1].split("##")[0]
    plaid = next(line for line in section.splitlines() if line.startswith("| plaid"))
    # distances are 100 x score in the fixture: plaid's final flat 0.99 and 0.88, mean 93.5 m
    assert "0% falls, 93.5 m" in plaid
    assert "—" in next(line for line in section.splitlines() if line.startswith("| parallel"))


def test_the_report_has_a_success_table_for_every_method(out: Path) -> None:
    text = write_report(out).read_text()
    section = text.split("## Success")[1].split("## Table 2")[0]
    plaid = next(line for line in section.splitlines() if line.startswith("| plaid"))
    # flat 1.000 ± 0, incline 0.6 ± 0.566, average 0.8, mixed 0.2; changes +0.000 and -0.400
    cells = [c.strip() for c in plaid.strip("|").split("|")]
    assert cells[2].startswith("1.000") and cells[3].startswith("0.600 ± 0.566")
    assert cells[4].startswith("0.800") and cells[5].startswith("0.200")
    assert cells[6].startswith("+0.000") and cells[7].startswith("-0.400")
    for method in CHAINS:
        assert any(line.startswith(f"| {method}") for line in section.splitlines())
    names, _, values = matrix(load_grid(out), "plaid", "success")
    assert names == CHAINS["plaid"]
    np.testing.assert_allclose(values[1], [0.6, 1.0, 0.2])  # tl_incline: flat 1 and 0.2
