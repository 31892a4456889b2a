"""The experiment report, on small hand-written experiment directories."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from plaid.experiment import report
from plaid.experiment.paper import TABLE1_RELATIVE_CHANGE, TABLE2_FINAL_SCORE
from plaid.experiment.report import load_grid, matrix, write_report

from .experiment_dir import CHAINS, out  # noqa: F401 (out: a fixture)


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
    # two tasks, not the paper's five: its numbers are not beside ours
    assert "| plaid (PLAiD) | 2/2 | 0.935 ± 0.078 | 0.655 ± 0.163 | 0.795 ± 0.120 |" in md
    assert "+0.100 ± 0.000 |" in md                     # Table 1, PLAiD on flat
    assert "-0.417 ± 0.118 |" in md                     # TL-Only forgets flat
    assert "| multitasker (MultiTasker) | 1/2 | 0.850 |" in md
    assert "(paper" not in md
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
    # status, success, Tables 2 and 1, the paper's claims, behaviour, per method the
    # seed-by-seed success, distance and falls, a success and a score matrix, and the steps to
    # learn (Figure 8)
    assert page.count("<table>") == tables == 7 + 5 * len(CHAINS) and "<h2>Status</h2>" in page
    assert "<h2>The paper's claims</h2>" in page
    assert "| seed 1 | 1.000 | 0.200 | 0.200 |" in md  # PLAiD's success, seed 1
    assert "<code>score_&lt;task&gt;</code>" in page


def test_a_report_of_nothing_finished_is_all_missing(out: Path, tmp_path: Path) -> None:
    for result in out.glob("stages/*/result.json"):
        result.unlink()
    for evals in out.glob("stages/*/eval.csv"):
        evals.unlink()
    md = write_report(out, report_dir=tmp_path / "elsewhere").read_text()
    assert "0 of 10 stages finished" in md
    assert f"| plaid (PLAiD) | 0/2 | {report.MISSING} | {report.MISSING} |" in md
    assert "distillation after it): no evaluations yet of a stage that learns a task" in md
    assert "Not rendered yet" in md


def test_the_papers_numbers_stand_beside_a_curriculum_of_its_five_tasks(out: Path) -> None:
    from plaid.experiment.paper import PAPER_CURRICULUM

    manifest = json.loads((out / "grid.json").read_text())
    (out / "grid.json").write_text(json.dumps(dict(manifest, tasks=list(PAPER_CURRICULUM))))
    md = write_report(out).read_text()
    assert "0.935 ± 0.078 (paper 0.891)" in md          # Table 2, PLAiD on flat
    assert "+0.100 ± 0.000 (paper +0.054)" in md        # Table 1, PLAiD on flat
    assert "-0.417 ± 0.118 (paper -0.065)" in md        # TL-Only forgets flat
    assert "| multitasker (MultiTasker) | 1/2 | 0.850 (paper 0.844) |" in md
    assert f"{report.MISSING} (paper 0.698)" in md     # the average needs all five


def test_the_status_score_is_the_stages_own_and_the_texts_follow_the_settings(out: Path
                                                                                ) -> None:
    for path in out.glob("stages/*/result.json"):
        result = json.loads(path.read_text())
        result.setdefault("summary", {})["score"] = 0.123  # the last training evaluation's
        for score in result["scores"].values():
            score["scoring"] = {"seconds": 20.0, "seed": 2000, "success_fraction": 0.5,
                                "checkpoint": "best"}
        path.write_text(json.dumps(result))
    md = write_report(out).read_text()
    # distill_incline seed 0 scored 0.99 on flat and 0.77 on incline: its own score, 0.880
    assert "| `distill_incline` | 0 | plaid | finished |" in md
    row = next(line for line in md.splitlines() if line.startswith("| `distill_incline` | 0 "))
    assert "| 0.880 |" in row and "0.123" not in md
    assert "covered 50 % of the target distance without falling" in md
    assert "(episodes of 20 s; the target distance is the target speed times that)" in md
    assert "80 %" not in md.split("## Success")[1] and "100 m" not in md


def test_extra_images_must_exist_and_be_embeddable(out: Path) -> None:
    with pytest.raises(ValueError, match="no such image"):
        write_report(out, extra_images={"gone": out / "gone.png"})
    (out / "walk.mp4").write_bytes(b"fake")
    with pytest.raises(ValueError, match="cannot embed a .mp4 file"):
        write_report(out, extra_images={"video": out / "walk.mp4"})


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


def test_the_report_says_how_its_scores_were_made(out: Path) -> None:
    assert "Scored:" not in write_report(out).read_text()  # an older plaid's results: no line
    settings = {"seconds": 20.0, "seed": 2000, "success_fraction": 0.8, "checkpoint": "best"}
    paths = sorted(out.glob("stages/*/result.json"))
    for i, path in enumerate(paths):
        result = json.loads(path.read_text())
        for score in result["scores"].values():  # the first stage's with 100 s episodes
            score["scoring"] = {**settings, "seconds": 100.0} if i == 0 else settings
        path.write_text(json.dumps(result))
    md = write_report(out).read_text()
    n = 3 * (len(paths) - 1)  # three evaluation tasks per stage
    assert (f"Scored: episodes of 20 s on terrains from seed 2000, success at 80 % of the "
            f"target distance, each stage's `best` checkpoint ({n} of the scores).") in md
    assert "Scored: episodes of 100 s on terrains from seed 2000" in md
    assert "(3 of the scores)." in md


def test_the_report_says_which_stages_train_on_pieces_of_the_zero_shot_terrain(out: Path
                                                                             ) -> None:
    md = write_report(out).read_text()
    assert "every policy is also scored on mixed (never trained on)" in md
    # distill_incline of seed 1 routes mixed's flat and incline pieces (its config.yaml); a
    # stage that has not finished says nothing
    (out / "stages/distill_incline-s1-0123456789/config.yaml").write_text(
        "routed_tasks: [mixed]\nenv:\n  training:\n    terrains:\n"
        "      mixed: {terrains: [flat, incline]}\n")
    (out / "stages/multi_incline-s1-0123456789").mkdir(exist_ok=True)
    (out / "stages/multi_incline-s1-0123456789/config.yaml").write_text(
        "routed_tasks: [mixed]\n")
    md = write_report(out).read_text()
    assert ("every policy is also scored on mixed (mixed's flat and incline pieces trained on "
            "by distill_incline); methods") in md
