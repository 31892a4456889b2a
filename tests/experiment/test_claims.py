"""The paper's claims read from an experiment's data: paired differences by seed, their 95 %
interval and the verdict, on a grid of the five methods whose numbers are worked by hand."""

from __future__ import annotations

import json

import pytest

from plaid.experiment.claims import claims_table, paper_claims
from plaid.experiment.manifest import load_grid
from plaid.experiment.publish import results_summary

SEEDS = (0, 1, 2)
# stage -> (role, tasks, new task, per seed: scores {task: success} (the score is the same),
# eval.csv or None, env steps)
FLAT = {"flat": 1.0, "incline": 0.0, "mixed": 0.2}
STAGES = {
    "rl_flat": ("rl", ["flat"], "flat", [FLAT] * 3, [None] * 3, 400),
    # TL-Only's final policy: it forgot flat
    "tl_incline": ("tl", ["incline"], "incline",
                   [{"flat": f, "incline": 0.8, "mixed": 0.3} for f in (0.5, 0.6, 0.4)],
                   ["steps,success\n100,0.5\n200,0.9\n300,1.0\n"] * 3, 300),
    "distill_incline": ("distill", ["flat", "incline"], None,
                        [{"flat": f, "incline": i, "mixed": 0.6}
                         for f, i in ((0.9, 0.8), (1.0, 0.7), (0.95, 0.8))], [None] * 3, 50),
    # MultiTasker reaches 0.9 on incline at 400 and 600 env steps, and never on seed 1
    "multi_incline": ("multitask", ["flat", "incline"], "incline", [FLAT] * 3,
                      ["steps,success,success_flat,success_incline\n200,0.5,1.0,0.0\n"
                       f"{n},0.95,1.0,{s}\n" for n, s in ((400, 0.9), (1000, 0.85), (600, 0.9))],
                      1000),
    "rl_incline": ("rl", ["incline"], "incline",
                   [{"flat": 0.0, "incline": i, "mixed": 0.0} for i in (0.0, 0.1, 0.2)],
                   ["steps,success\n100,0.0\n"] * 3, 300),
    "distill_all_parallel": ("distill", ["flat", "incline"], None, [FLAT] * 3, [None] * 3, 50),
    "distill_all_tlod": ("distill", ["flat", "incline"], None,
                         [{"flat": f, "incline": i, "mixed": 0.6}
                          for f, i in ((1.0, 0.8), (0.9, 0.7), (0.95, 0.8))], [None] * 3, 50),
}
CHAINS = {"plaid": ["rl_flat", "tl_incline", "distill_incline"],
          "multitasker": ["rl_flat", "multi_incline"],
          "parallel": ["rl_flat", "rl_incline", "distill_all_parallel"],
          "tl-only": ["rl_flat", "tl_incline"],
          "tl-only-distill": ["rl_flat", "tl_incline", "distill_all_tlod"]}


def write_grid(root, chains=CHAINS, finished=SEEDS):
    """An experiment directory of ``chains`` over seeds 0-2, with ``finished`` seeds' stages
    done (the rest not started)."""
    out = {}
    for method, names in chains.items():
        out[method] = {}
        for seed in SEEDS:
            out[method][str(seed)] = []
            for name in names:
                role, tasks, new, scores, rows, steps = STAGES[name]
                run = root / "stages" / f"{name}-s{seed}-0123456789"
                run.mkdir(parents=True, exist_ok=True)
                if seed in finished:
                    if rows[seed]:
                        (run / "eval.csv").write_text(rows[seed])
                    scored = {t: {"success": v, "score": v, "distance": 100 * v,
                                  "fall_rate": 1 - v} for t, v in scores[seed].items()}
                    (run / "result.json").write_text(json.dumps(
                        {"summary": {"steps": steps, "minutes": 1.0}, "wall_minutes": 1.0,
                         "scores": scored}))
                out[method][str(seed)].append({"name": name, "role": role, "tasks": tasks,
                                               "new_task": new, "dir": f"stages/{run.name}"})
    (root / "grid.json").write_text(json.dumps({
        "tasks": ["flat", "incline"], "eval_tasks": ["flat", "incline", "mixed"],
        "methods": list(chains), "seeds": list(SEEDS), "chains": out}))
    return load_grid(root)


def by_text(claims):
    return {(c.text, c.measure.split(",")[0]): c for c in claims}


def test_each_claim_is_a_paired_difference_with_its_interval(tmp_path):
    claims = paper_claims(write_grid(tmp_path))
    forgets = [c for c in claims if c.text == "PLAiD forgets less than TL-Only"]
    # success change averaged over flat and incline: PLAiD -0.05, -0.05, -0.025 (flat 0.9, 1.0,
    # 0.95 against 1.0; incline 0.8, 0.7, 0.8 against 0.8); TL-Only -0.25, -0.2, -0.3
    success = forgets[0]
    assert success.differences == pytest.approx({0: 0.2, 1: 0.15, 2: 0.275})
    assert success.mean == pytest.approx(0.208333, abs=1e-6)
    # std 0.0629153, half-width 4.303 * 0.0629153 / sqrt(3)
    assert success.interval == pytest.approx((0.052031, 0.364636), abs=1e-5)
    assert success.verdict == "holds"
    # the score's relative change: incline 0.7 against 0.8 is -0.125
    assert forgets[1].differences == pytest.approx({0: 0.2, 1: 0.1375, 2: 0.275})

    samples = [c for c in claims if c.other == "multitasker"]
    # PLAiD: 200 env steps to learn incline + its distillation's 50; MultiTasker 400, its whole
    # 1000 (never at the bar: censored), 600
    assert [c.differences for c in samples] == [{0: 150, 1: 750, 2: 350}] * 2
    assert [c.censored for c in samples] == [1, 1]

    parallel = next(c for c in claims if c.text == "Parallel fails on incline")
    assert parallel.differences == pytest.approx({0: 0.8, 1: 0.7, 2: 0.6})
    assert parallel.interval == pytest.approx((0.7 - 0.248428, 0.7 + 0.248428), abs=1e-5)
    assert parallel.verdict == "holds"

    tlod = [c for c in claims if c.other == "tl-only-distill"]
    # averaged over the curriculum: 0.85, 0.85, 0.875 against 0.9, 0.8, 0.875; mixed alike
    assert tlod[0].differences == pytest.approx({0: -0.05, 1: 0.05, 2: 0.0})
    assert [c.verdict for c in tlod] == ["not shown", "not shown"]


def test_the_verdict_reads_the_sign_of_the_whole_interval(tmp_path):
    claims = by_text(paper_claims(write_grid(tmp_path)))
    worse = claims[("Parallel fails on incline", "the expert's success on its task")]
    flipped = type(worse)(worse.text, worse.measure, worse.other,
                          {s: -d for s, d in worse.differences.items()})
    assert flipped.verdict == "the opposite holds"
    assert type(worse)("x", "y", "z").verdict == "not measured"


def test_one_finished_seed_is_an_anecdote(tmp_path):
    claims = paper_claims(write_grid(tmp_path, finished=(1,)))
    assert {c.verdict for c in claims} == {"one seed"}
    assert claims[0].interval is None


def test_the_report_table_and_the_summary_hold_them(tmp_path):
    grid = write_grid(tmp_path)
    table = "\n".join(claims_table(grid))
    assert "| PLAiD forgets less than TL-Only | change of success" in table
    assert "| 3 | +0.208 | +0.052 to +0.365 | holds |" in table
    assert "| 3 | +0.00 M | -0.00 M to +0.00 M | not shown (1 censored) |" in table
    record = results_summary(grid)["claims"][0]
    assert record["differences"] == {"0": 0.2, "1": 0.15, "2": 0.275}
    assert record["verdict"] == "holds" and record["against"] == "tl-only"


def test_plaid_alone_has_no_claim_to_test(tmp_path):
    grid = write_grid(tmp_path, chains={"plaid": CHAINS["plaid"]})
    assert paper_claims(grid) == []
    assert "None to test" in claims_table(grid)[0]
    assert "claims" not in results_summary(grid)
