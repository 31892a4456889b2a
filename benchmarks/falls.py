"""Where a policy falls: each fall classified by the terrain around it.

Runs the policy of ``--run`` (a run or stage directory, or a checkpoint) on ``--episodes``
terrains of ``--task`` (default ``mixed``), as ``plaid eval`` does (the paper's ranges, seed
``--seed``, ``--terrain`` overrides as in ``plaid eval``), and classifies every fall by the
ground from 2 m behind the root to 1 m ahead of it where the episode ended:

* ``gap``: a drop of more than ``GAP_DROP`` between two neighbouring height samples;
* ``step``: a rise or drop of more than ``STEP_RISE`` between two neighbouring samples;
* ``incline``: otherwise, a median slope of at least ``INCLINE_DEG`` degrees (up or down);
* ``slopes``: otherwise, any slope of more than 1 degree;
* ``flat``: level ground.

For each fall on an incline it also reports how far into the constant-slope run the root was
and how far that run goes on ahead (``into_m``, ``to_end_m``), and the root's mean speed over
the last second (negative: sliding back). ``footholds`` says how the feet meet the gaps on
the way: the steps with a heel or toe sphere that bears on nothing (at the ground's level over a
gap, ``plaid.task.reward.hanging_soles``, what ``training.foothold`` charges), per gap
the root passed and as a share of all steps. Prints one JSON line with ``--json``.

    python benchmarks/falls.py --run out/plaid/stages/distill_gaps-s0-<key> --episodes 30 \\
        --seed 2000 --json
    python benchmarks/falls.py --run RUN --task incline --terrain ramp_length=[6,10] --json
"""

from __future__ import annotations

import argparse
import collections
import dataclasses

import mujoco
import numpy as np
import torch

from plaid.cli import eval_env_config
from plaid.physics import terrain as terrains
from plaid.physics.biped import BipedIndex, build_model
from plaid.task.reward import hanging_soles
from plaid.train.evaluate import Evaluator
from plaid.train.runner import load_policy

from _report import emit

WINDOW = (-2.0, 1.0)
"""The ground classified, in metres from the root where the episode ended."""
GAP_DROP = 0.4
"""A drop (m) between neighbouring samples that only a gap has (the paper's are 0.85 m deep)."""
STEP_RISE = 0.04
"""A rise or drop (m) between neighbouring 2.5 cm samples that no incline or slope has (a 45
degree slope rises 2.5 cm per sample)."""
INCLINE_DEG = 15.0
"""A median slope of at least this many degrees is an incline (slopes' pieces are gentler on
average; the paper's inclines are 20-25 degrees)."""
SAME_SLOPE_DEG = 3.0
"""Neighbouring samples whose slopes differ by less than this belong to the same run."""


def classify(xs: np.ndarray, heights: np.ndarray, x: float) -> str:
    """The kind of ground around ``x`` (see the module docstring)."""
    inside = (xs >= x + WINDOW[0]) & (xs <= x + WINDOW[1])
    dz = np.diff(heights[inside])
    if (dz < -GAP_DROP).any():
        return "gap"
    if (np.abs(dz) > STEP_RISE).any():
        return "step"
    slope = np.degrees(np.arctan(dz / (xs[1] - xs[0])))
    if abs(float(np.median(slope))) >= INCLINE_DEG:
        return "incline"
    return "slopes" if (np.abs(slope) > 1.0).any() else "flat"


def slope_run(xs: np.ndarray, heights: np.ndarray, x: float) -> tuple[float, float]:
    """How far ``x`` is into the run of constant slope it stands on, and how far the run goes
    on ahead of it (m)."""
    slope = np.degrees(np.arctan(np.diff(heights) / (xs[1] - xs[0])))
    here = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(slope) - 1))
    same = np.abs(slope - slope[here]) < SAME_SLOPE_DEG
    start = here
    while start > 0 and same[start - 1]:
        start -= 1
    end = here
    while end < len(slope) - 1 and same[end + 1]:
        end += 1
    return x - xs[start], xs[end + 1] - x


def where_falls_are(result: dict, control_hz: float) -> dict:
    """The falls of an evaluator's recorded result, each classified, and their counts."""
    falls, counts = [], collections.Counter()
    for i, fell in enumerate(result["falls"]):
        if not fell:
            continue
        profile, path = result["profiles"][i], result["trajectory"][i, :, 0]
        last = episode_end(path)
        x = float(path[last])
        xs = profile.grid.x
        kind = classify(xs, profile.heights, x)
        counts[kind] += 1
        second = max(0, last - int(round(control_hz)))
        fall = {"episode": i, "x": round(x, 2), "seconds": round(last / control_hz, 2),
                "ground": kind,
                "speed_last_second": round((x - float(path[second])) * control_hz
                                           / max(last - second, 1), 2)}
        if kind == "incline":
            into, to_end = slope_run(xs, profile.heights, x)
            fall.update(into_m=round(into, 2), to_end_m=round(to_end, 2))
        falls.append(fall)
    return {"falls": len(falls), "by_ground": dict(counts), "each": falls}


def episode_end(path: np.ndarray) -> int:
    """The last frame of a recorded root path that moved (it holds its value once ended)."""
    return int(np.flatnonzero(np.diff(path) != 0)[-1]) + 1 if np.ptp(path) > 0 else 0


def footholds(result: dict, model: mujoco.MjModel) -> dict:
    """How often the recorded episodes' feet bear on nothing: steps with at least one hanging
    sole, per gap the root passed and as a share of the steps walked."""
    index, data = BipedIndex.of(model), mujoco.MjData(model)
    hanging_steps, steps, gaps = 0, 0, 0
    for i, profile in enumerate(result["profiles"]):
        frames = result["trajectory"][i, : episode_end(result["trajectory"][i, :, 0]) + 1]
        soles = np.empty((len(frames), len(index.sole_geoms), 2))
        for t, qpos in enumerate(frames):
            data.qpos[:] = qpos
            mujoco.mj_kinematics(model, data)
            soles[t] = data.geom_xpos[index.sole_geoms][:, ::2]
        # every frame stands on the same profile: views of it, one row per frame, not copies
        rows = (len(frames), len(profile.heights))
        heights = np.broadcast_to(profile.heights, rows)
        surface = np.broadcast_to(terrains.surface(profile.heights, profile.grid.dx), rows)
        hanging = hanging_soles(soles, index.sole_radius, heights, surface,
                                profile.grid.x_min, profile.grid.dx)
        hanging_steps += int((hanging > 0).sum())
        steps += len(frames)
        xs, drops = profile.grid.x, np.diff(profile.heights) < -GAP_DROP
        gaps += int((xs[1:][drops] < frames[-1, 0]).sum())
    return {"hanging_steps": hanging_steps, "gaps_passed": gaps,
            "hanging_steps_per_gap": round(hanging_steps / max(gaps, 1), 3),
            "hanging_share": round(hanging_steps / max(steps, 1), 4)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="run or stage directory, or checkpoint")
    parser.add_argument("--task", default="mixed")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seconds", type=float, default=100.0)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--terrain", action="append", default=[], metavar="FIELD=VALUE",
                        help="override a field of the task's terrain, as in plaid eval")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    torch.set_num_threads(1)
    act, train = load_policy(args.run)
    env_config = eval_env_config(dataclasses.replace(train.env_config, terrain_params={}),
                                 args.task, args.terrain)
    result = Evaluator(env_config, args.task, args.episodes, args.seconds, args.seed)(
        act, record=True)
    emit({
        "run": args.run, "task": args.task, "terrain": env_config.terrain_params,
        "episodes": args.episodes, "seconds": args.seconds, "seed": args.seed,
        "fall_rate": result["fall_rate"], "distance": round(result["distance"], 2),
        "success": result["success"],
        **where_falls_are(result, env_config.control_hz),
        "footholds": footholds(result, build_model(env_config.grid, env_config.substeps)),
    }, args.json)


if __name__ == "__main__":
    main()
