"""Scoring a policy on every task: task by task against all tasks in one vectorised pass.

Scores the policy of ``--run`` (a run or stage directory, or a checkpoint) on the paper's six
evaluation tasks, ``--episodes`` 100 s episodes each, twice in the same process: one
``Evaluator`` per task in turn (how stages were scored before), then one ``Evaluator`` over all
the tasks at once. Reports both wall clocks, their ratio, and whether every number agrees.
With ``--threads-too`` the one pass runs again with PyTorch on 2 threads (the trainer's, which
scoring used before issue 10): both wall clocks and their ratio. With ``--module-too`` it runs
again with the policy called as a module (``policy(obs)``, how evaluations called it before the
frozen copy, ``GaussianPolicy.as_numpy``): both wall clocks, their ratio, and whether the numbers
agree. With ``--parts`` it runs the one pass once more with its parts timed: the physics
(``BatchPhysics.step``: ``mujoco.batch``'s steps and their failure checks), the env's Python
around them, the policy's calls, and the evaluator's own loop. ``--tasks`` scores other tasks
than the six (``--tasks gaps --episodes 5 --seed 1000`` is a training evaluation's shape).

With ``--stages OUT`` (an experiment directory, such as ``make run``'s ``out/plaid``) it scores
every scored stage of the experiment again, on the tasks and episodes its ``result.json`` holds:
stage by stage (``evaluation.score_at: stage``), then every stage in one pass
(``evaluation.score_at: end``, ``plaid.experiment.stage.score_policies``). Reports both wall
clocks, their ratio, whether the two agree, and whether they agree with the stored results.

    python benchmarks/scoring.py --run out/plaid/stages/distill_gaps-s0-<key> --json
    python benchmarks/scoring.py --run out/plaid/stages/tl_gaps-s0-<key> --tasks gaps \
        --episodes 5 --seed 1000 --parts --json
    python benchmarks/scoring.py --stages out/plaid --json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import torch

from plaid.experiment.config import load_experiment
from plaid.experiment.manifest import load_grid
from plaid.experiment.stage import score_policies
from plaid.physics.terrain import PAPER_TERRAINS
from plaid.train.evaluate import Evaluator
from plaid.train.runner import load_policy, load_policy_module

from _report import emit, timed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--run", help="run or stage directory, or checkpoint")
    where.add_argument("--stages", type=Path,
                       help="experiment directory: its stages by stage, then in one pass")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=100.0)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--threads-too", action="store_true",
                        help="also time the one pass with PyTorch on 2 threads")
    parser.add_argument("--module-too", action="store_true",
                        help="also time the one pass with the policy called as a module")
    parser.add_argument("--parts", action="store_true",
                        help="also time the one pass's physics, env Python and policy apart")
    parser.add_argument("--tasks", default=",".join(PAPER_TERRAINS),
                        help="comma-separated tasks (default: the paper's six)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    torch.set_num_threads(1)  # as the trainer's rollouts: mujoco.batch has the cores
    if args.stages is not None:
        emit(stages_together(args.stages), args.json)
        return
    act, train = load_policy(args.run)
    env_config = dataclasses.replace(train.env_config, terrain_params={})
    tasks = tuple(t for t in args.tasks.split(",") if t)

    start = time.perf_counter()
    one_by_one = {t: Evaluator(env_config, t, args.episodes, args.seconds, args.seed)(act)
                  for t in tasks}
    sequential = time.perf_counter() - start
    start = time.perf_counter()
    batched = Evaluator(env_config, tasks, args.episodes, args.seconds, args.seed).evaluate(act)
    together = time.perf_counter() - start
    threads = {}
    if args.threads_too:
        start = time.perf_counter()
        two = Evaluator(env_config, tasks, args.episodes, args.seconds, args.seed,
                        torch_threads=2).evaluate(act)
        on_two = time.perf_counter() - start
        threads = {"batched_minutes_2_threads": round(on_two / 60.0, 3),
                   "one_thread_speedup": round(on_two / together, 3),
                   "success_2_threads": {t: r["success"] for t, r in two.items()}}
    module = {}
    if args.module_too:
        policy, _ = load_policy_module(args.run)

        @torch.no_grad()
        def call(obs):
            return policy(torch.as_tensor(obs, dtype=torch.float32)).numpy()

        start = time.perf_counter()
        as_module = Evaluator(env_config, tasks, args.episodes, args.seconds,
                              args.seed).evaluate(call)
        module_time = time.perf_counter() - start
        module = {"batched_minutes_module": round(module_time / 60.0, 3),
                  "frozen_speedup": round(module_time / together, 3),
                  "same_results_module": as_module == batched}
    parts = timed_parts(Evaluator(env_config, tasks, args.episodes, args.seconds, args.seed),
                        act) if args.parts else {}
    emit({
        "run": args.run,
        "tasks": list(tasks),
        "episodes_per_task": args.episodes,
        "seconds_per_episode": args.seconds,
        "task_by_task_minutes": round(sequential / 60.0, 3),
        "batched_minutes": round(together / 60.0, 3),
        "speedup": round(sequential / together, 3),
        "same_results": one_by_one == batched,
        "success": {t: r["success"] for t, r in batched.items()},
        **threads,
        **module,
        **parts,
    }, args.json)


def scored_stages(out: Path) -> list[tuple[Path, list[str], int]]:
    """``(stage_dir, tasks, episodes)`` of every scored stage of the experiment in ``out``, in
    the order its chains list them, from each ``result.json``'s scores."""
    grid, stages, seen = load_grid(out), [], set()
    for method in grid.methods:
        for seed in grid.seeds:
            for entry in grid.chain(method, seed):
                scores = (grid.result(entry) or {}).get("scores") or {}
                if entry.dir in seen or not scores:
                    continue
                seen.add(entry.dir)
                counts = {s["episodes"] for s in scores.values()}
                if len(counts) != 1:
                    raise ValueError(f"{entry.dir}: tasks scored on different episode counts "
                                     f"{sorted(counts)}")
                stages.append((out / entry.dir, list(scores), counts.pop()))
    return stages


def stages_together(out: Path) -> dict:
    """The experiment's scored stages scored stage by stage, then in one pass: the minutes of
    each way, and whether the numbers agree with each other and with the stored results."""
    evaluation = load_experiment(out / "experiment.yaml").evaluation
    stages = scored_stages(out)
    if not stages:
        raise SystemExit(f"{out}: no scored stage")
    start = time.perf_counter()
    alone = [score_policies([stage], evaluation)[0][0] for stage in stages]
    by_stage = time.perf_counter() - start
    start = time.perf_counter()
    together = score_policies(stages, evaluation)
    one_pass = time.perf_counter() - start
    stored = [json.loads((d / "result.json").read_text())["scores"] for d, _, _ in stages]
    return {
        "out": str(out),
        "stages": [d.name for d, _, _ in stages],
        "episodes": sum(len(tasks) * n for _, tasks, n in stages),
        "by_stage_minutes": round(by_stage / 60.0, 3),
        "one_pass_minutes": round(one_pass / 60.0, 3),
        "speedup": round(by_stage / one_pass, 3),
        "one_pass_shares": [round(m, 3) for _, m in together],
        "same_results": [s for s, _ in together] == alone,
        # the numbers, not the settings record (which results of an older plaid lack)
        "same_as_stored": [_numbers(s) for s, _ in together] == [_numbers(s) for s in stored],
    }


def _numbers(scores: dict) -> dict:
    """A stage's scores by task without the settings each records (``scoring``)."""
    return {task: {k: v for k, v in score.items() if k != "scoring"}
            for task, score in scores.items()}


def timed_parts(evaluator: Evaluator, act) -> dict:
    """One :meth:`Evaluator.evaluate` of ``act`` with its parts timed (seconds): the physics'
    steps, the env's step around them, the policy's calls, and the rest (the evaluator's loop)."""
    env, physics = evaluator.env, evaluator.env.physics
    seconds = {"physics": 0.0, "env": 0.0, "policy": 0.0}
    physics.step = timed(seconds, "physics", physics.step)
    env.step = timed(seconds, "env", env.step)
    start = time.perf_counter()
    evaluator.evaluate(timed(seconds, "policy", act))
    total = time.perf_counter() - start
    return {"parts_seconds": {
        "total": round(total, 2), "physics": round(seconds["physics"], 2),
        "env_python": round(seconds["env"] - seconds["physics"], 2),
        "policy": round(seconds["policy"], 2),
        "loop": round(total - seconds["env"] - seconds["policy"], 2)}}


if __name__ == "__main__":
    main()
