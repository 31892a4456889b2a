"""The paper's claims, read from an experiment's data: each one a difference between PLAiD and
another method, paired by seed (the same seed's flat expert starts both), with its mean and
95 % interval over the seeds where both have finished.

    grid = load_grid("results/compare")
    for claim in paper_claims(grid):
        claim.text, claim.mean, claim.interval, claim.verdict   # "holds", "not shown", ...

Every difference is signed so that a positive one supports the claim. A verdict is read from
the interval alone: ``holds`` where it lies above 0, ``the opposite holds`` where it lies below,
``not shown`` where it spans 0, ``one seed`` with a single pair (an anecdote) and ``not
measured`` with none. The claims (section 6 of the paper):

* **PLAiD forgets less than TL-Only**: the change of each task's success, final policy against
  the task's expert (as the success table's), averaged over the curriculum; PLAiD's minus
  TL-Only's. Then the same with the paper's score (Table 1's relative change).
* **PLAiD learns a new skill with fewer env steps than MultiTasker as the skills add up**: per
  new skill, MultiTasker's env steps to its first training evaluation at
  :data:`~plaid.experiment.learning.LEARNED` success on it, minus PLAiD's, which also pays for
  the distillation after its transfer stage (one policy has every skill only then); a stage
  that never reached the bar counts its whole run, a lower bound (``censored``); and the sum
  over the new skills.
* **Parallel fails past flat**: per skill after the first, PLAiD's expert's success on its
  task minus Parallel's (RL from scratch, same budget).
* **TL-Only with Distill against PLAiD**: the final policy's success averaged over the
  curriculum, and on mixed terrain; PLAiD's minus TL-Only with Distill's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from plaid.experiment.learning import steps_to_learn
from plaid.experiment.manifest import GridView
from plaid.experiment.measures import (AVERAGE, expert_stage, final_by_seed, forgetting_by_seed,
                                       mean_interval, task_columns)

VERDICTS = ("holds", "the opposite holds", "not shown", "one seed", "not measured")


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims as measured: ``differences`` maps a seed to PLAiD's number
    minus the other method's (signed so that positive supports the claim)."""

    text: str
    measure: str
    other: str
    differences: dict[int, float] = field(default_factory=dict)
    censored: int = 0
    """How many seeds' differences count a run that never learned the skill (a lower bound)."""

    @property
    def mean(self) -> float | None:
        return float(np.mean(list(self.differences.values()))) if self.differences else None

    @property
    def interval(self) -> tuple[float, float] | None:
        return mean_interval(list(self.differences.values()))

    @property
    def verdict(self) -> str:
        if not self.differences:
            return "not measured"
        if self.interval is None:
            return "one seed"
        low, high = self.interval
        return "holds" if low > 0 else "the opposite holds" if high < 0 else "not shown"

    def record(self) -> dict[str, Any]:
        """The claim as ``summary.json`` keeps it."""
        interval = self.interval
        return {"claim": self.text, "measure": self.measure, "against": self.other,
                "differences": {str(s): round(d, 6) for s, d in sorted(self.differences.items())},
                "mean": None if self.mean is None else round(self.mean, 6),
                "interval": None if interval is None else [round(v, 6) for v in interval],
                "censored": self.censored, "verdict": self.verdict}


def _paired(first: dict[int, float], second: dict[int, float]) -> dict[int, float]:
    """seed -> first - second, for the seeds both have."""
    return {s: first[s] - second[s] for s in first if s in second}


def _average_change(grid: GridView, method: str, measure: str) -> dict[int, float]:
    """seed -> the change of ``measure``, final against expert, averaged over the curriculum
    (seeds with every task)."""
    by_seed = forgetting_by_seed(grid, method, measure)
    rows = {s: v for s, v in by_seed.items() if grid.tasks and all(t in v for t in grid.tasks)}
    return dict(zip(rows, task_columns(rows, grid.tasks)[AVERAGE]))


def _final(grid: GridView, method: str, task: str | None) -> dict[int, float]:
    """seed -> the final policy's success on ``task`` (None: averaged over the curriculum)."""
    out = {}
    for seed, row in final_by_seed(grid, method, "success").items():
        if task is None and all(t in row for t in grid.tasks):
            out[seed] = float(np.mean([row[t] for t in grid.tasks]))
        elif task is not None and task in row:
            out[seed] = row[task]
    return out


def _expert_success(grid: GridView, method: str, task: str) -> dict[int, float]:
    """seed -> the success of ``method``'s expert for ``task`` on it, where it has finished."""
    out = {}
    for seed in grid.seeds:
        stage = expert_stage(grid.chain(method, seed), task)
        scored = (grid.result(stage) or {}).get("scores", {}).get(task) if stage else None
        if scored is not None and scored.get("success") is not None:
            out[seed] = float(scored["success"])
    return out


def _learning_cost(grid: GridView, method: str, seed: int, task: str
                   ) -> tuple[float, bool] | None:
    """The env steps ``method`` spent to hold ``task`` in one policy, and whether the count is
    censored (the stage never reached the bar: its whole run, a lower bound); None while the
    stages have not finished. PLAiD's cost adds the distillation after its transfer stage."""
    chain = grid.chain(method, seed)
    stage = expert_stage(chain, task)
    result = grid.result(stage) if stage is not None else None
    if result is None:
        return None
    learned = steps_to_learn(grid, stage, task)
    steps = float(result["summary"]["steps"] if learned is None else learned)
    after = chain.index(stage) + 1
    if method == "plaid" and after < len(chain) and chain[after].role == "distill":
        distilled = grid.result(chain[after])
        if distilled is None:
            return None
        steps += float(distilled["summary"]["steps"])
    return steps, learned is None


def _samples_claims(grid: GridView) -> list[Claim]:
    """Per new skill and summed: MultiTasker's cost minus PLAiD's (positive: PLAiD needs
    fewer)."""
    claims: list[Claim] = []
    censored_total: set[int] = set()
    new_tasks = grid.tasks[1:]
    per_task: dict[str, dict[int, float]] = {}
    for task in new_tasks:
        differences, censored = {}, set()
        for seed in grid.seeds:
            plaid, multi = (_learning_cost(grid, m, seed, task) for m in ("plaid", "multitasker"))
            if plaid is None or multi is None:
                continue
            differences[seed] = multi[0] - plaid[0]
            if plaid[1] or multi[1]:
                censored.add(seed)
        per_task[task] = differences
        censored_total |= censored
        claims.append(Claim(f"PLAiD learns {task} (skill {grid.tasks.index(task) + 1}) with "
                            "fewer env steps than MultiTasker",
                            "env steps to hold it in one policy, MultiTasker's minus PLAiD's",
                            "multitasker", differences, len(censored)))
    seeds = [s for s in grid.seeds if all(s in per_task[t] for t in new_tasks)]
    totals = {s: float(sum(per_task[t][s] for t in new_tasks)) for s in seeds}
    claims.append(Claim("PLAiD learns the new skills with fewer env steps than MultiTasker",
                        "the same, summed over the skills after the first", "multitasker",
                        totals, len(censored_total & set(seeds))))
    return claims


def paper_claims(grid: GridView) -> list[Claim]:
    """Each of the paper's claims that the grid's methods can test (PLAiD and the other
    method both in it), in the paper's order."""
    have = set(grid.methods)
    if "plaid" not in have:
        return []
    claims: list[Claim] = []
    if "tl-only" in have:
        for measure, what in (("success", "change of success, final - expert, averaged over "
                               "the curriculum; PLAiD's minus TL-Only's"),
                              ("score", "relative change of the score (Table 1's average); "
                               "PLAiD's minus TL-Only's")):
            claims.append(Claim("PLAiD forgets less than TL-Only", what, "tl-only",
                                _paired(_average_change(grid, "plaid", measure),
                                        _average_change(grid, "tl-only", measure))))
    if "multitasker" in have and len(grid.tasks) > 1:
        claims += _samples_claims(grid)
    if "parallel" in have:
        for task in grid.tasks[1:]:
            claims.append(Claim(f"Parallel fails on {task}",
                                "the expert's success on its task, PLAiD's (transfer) minus "
                                "Parallel's (from scratch)", "parallel",
                                _paired(_expert_success(grid, "plaid", task),
                                        _expert_success(grid, "parallel", task))))
    if "tl-only-distill" in have:
        finals: list[tuple[str, Callable[[str], dict[int, float]]]] = [
            ("the final policy's success averaged over the curriculum",
             lambda m: _final(grid, m, None))]
        if "mixed" in grid.eval_tasks:
            finals.append(("the final policy's success on mixed terrain",
                           lambda m: _final(grid, m, "mixed")))
        for what, read in finals:
            claims.append(Claim("PLAiD crosses more than TL-Only with Distill",
                                f"{what}; PLAiD's minus TL-Only with Distill's",
                                "tl-only-distill",
                                _paired(read("plaid"), read("tl-only-distill"))))
    return claims


def _number(value: float, steps: bool) -> str:
    return f"{value / 1e6:+.2f} M" if steps else f"{value:+.3f}"


def claims_table(grid: GridView) -> list[str]:
    """The report's table of :func:`paper_claims`: per claim its measure, the seeds paired,
    the mean difference and its 95 % interval, and the verdict."""
    claims = paper_claims(grid)
    if not claims:
        return ["None to test: the paper's claims compare PLAiD with MultiTasker, Parallel, "
                "TL-Only and TL-Only with Distill, and this experiment has "
                f"{', '.join(grid.methods)}."]
    lines = ["| claim | measure (positive supports it) | seeds | mean | 95 % interval | "
             "verdict |", "|---|---|---|---|---|---|"]
    for claim in claims:
        steps = claim.other == "multitasker"
        mean = "—" if claim.mean is None else _number(claim.mean, steps)
        interval = ("—" if claim.interval is None else
                    f"{_number(claim.interval[0], steps)} to {_number(claim.interval[1], steps)}")
        verdict = claim.verdict + (f" ({claim.censored} censored)" if claim.censored else "")
        lines.append(f"| {claim.text} | {claim.measure} | {len(claim.differences)} | {mean} | "
                     f"{interval} | {verdict} |")
    return lines
