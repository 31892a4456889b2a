"""What MuJoCo's own options, and the terrain's collision geometry, cost and change in a step.

Records the physics states of bipeds walking every evaluation task (the policy of ``--run``,
``--episodes`` episodes of each of the six tasks in one env; without ``--run``, small random
actions on each task), then steps copies of the same models from the same states with the
same controls, one variant of the model's options at a time, in alternating blocks so that the
machine's noise falls on every variant alike. For each variant: env steps per second (one
control step of ``substeps`` physics steps), its speed over the default options measured in
the same run, the mean contacts and solver iterations at the end of a step, and how far one
control step from the same state moves the joints and the root away from the default's
(``max_dq``, ``max_dv``: the largest difference in any coordinate).

Two kinds of variant:

* the solver and its flags (``tolerance``, ``iterations``, ``ls_iterations``, the CG solver,
  the elliptic cone, no warm start, no sensors), and the contact and constraint stages switched
  off altogether (``no_contact``: not a physics to use, the cost of contacts in a step);
* the ground's geometry, on the flat rows only: the height field at twice its spacing, an
  infinite plane, and 64 boxes of 2 m (what a collision with primitives instead of the height
  field would cost).

    python benchmarks/physics_options.py --run out/plaid/stages/distill_gaps-s0-<key> --json
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import time

import mujoco
import mujoco.batch
import numpy as np
import torch

from plaid.envs.config import EnvConfig
from plaid.physics.biped import build_model, load_spec
from plaid.physics.terrain import PAPER_TERRAINS
from plaid.train.evaluate import Evaluator
from plaid.train.runner import load_policy

from _report import emit

TASKS = PAPER_TERRAINS  # the six evaluation tasks, flat first
_D = mujoco.mjtDisableBit
SOLVER_VARIANTS = {
    "default": {},
    "tolerance_1e-6": {"tolerance": 1e-6},
    "tolerance_1e-4": {"tolerance": 1e-4},
    "iterations_3": {"iterations": 3},
    "ls_iterations_5": {"ls_iterations": 5},
    "solver_cg": {"solver": mujoco.mjtSolver.mjSOL_CG},
    "cone_elliptic": {"cone": mujoco.mjtCone.mjCONE_ELLIPTIC},
    "no_warmstart": {"disableflags": _D.mjDSBL_WARMSTART},
    "no_sensor": {"disableflags": _D.mjDSBL_SENSOR},
    "no_contact": {"disableflags": _D.mjDSBL_CONTACT},
}


def record(env_config: EnvConfig, policy, episodes: int, steps: int, seed: int):
    """The models of an env of ``episodes`` of each task, and its physics states and controls
    before each of ``steps`` control steps (one kept in three, from step 30 on)."""
    evaluator = Evaluator(env_config, TASKS, episodes=episodes, seconds=steps / 30 + 1, seed=seed)
    env = evaluator.env
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    blocks = [slice(i * episodes, (i + 1) * episodes) for i in range(len(TASKS))]
    states, ctrls = [], []
    for k in range(steps):
        if policy is None:
            actions = rng.uniform(-0.3, 0.3, (env.num_envs, 11))
        else:
            actions = np.concatenate([policy(obs[b]) for b in blocks])
        state = env.batch.state.copy()
        obs, *_ = env.step(actions)
        if k >= 30 and k % 3 == 0:
            states.append(state)
            ctrls.append(env.physics.ctrl.copy())
    return env.models, np.array(states), np.array(ctrls)


def with_options(model: mujoco.MjModel, options: dict) -> mujoco.MjModel:
    model = copy.copy(model)
    for name, value in options.items():
        if name == "disableflags":
            model.opt.disableflags |= value
        else:
            setattr(model.opt, name, value)
    return model


def ground_variant(kind: str, grid, timestep: float) -> mujoco.MjModel:
    """The biped on flat ground of another geometry than ``grid``'s height field."""
    if kind == "hfield_dx_x2":
        model = build_model(dataclasses.replace(grid, dx=2 * grid.dx), substeps=1)
        model.opt.timestep = timestep
        return model
    spec = load_spec()
    spec.option.timestep = timestep
    ground = spec.geom("terrain")
    ground.hfieldname = ""
    if kind == "plane":
        ground.type, ground.size, ground.pos = mujoco.mjtGeom.mjGEOM_PLANE, [0, 0, 1], [0, 0, 0]
    elif kind == "boxes_64":
        length = 2.0
        for k in range(64):
            box = ground if k == 0 else spec.worldbody.add_geom(contype=0, conaffinity=1)
            box.type, box.size = mujoco.mjtGeom.mjGEOM_BOX, [length / 2, 0.5, 0.5]
            box.pos = [grid.x_min + length * (k + 0.5), 0, -0.5]
    else:
        raise ValueError(f"unknown ground {kind!r}")
    return spec.compile()


class Variant:
    """A persistent batch of ``models``, timed over the recorded states."""

    def __init__(self, models: list, threads: int, substeps: int):
        self.batch = mujoco.batch.Batch(models[0], len(models), threads, persistent=True)
        self.batch.set_models(models)
        b = self.batch
        self.ctrl, self.qpos, self.qvel = b.bind("ctrl"), b.bind("qpos"), b.bind("qvel")
        self.ncon, self.niter = b.bind("ncon"), b.bind("solver_niter")
        self.substeps, self.seconds, self.steps = substeps, 0.0, 0
        self.after: dict[int, np.ndarray] = {}
        self.contacts: list[float] = []
        self.iterations: list[float] = []

    def step(self, j: int, state: np.ndarray, ctrl: np.ndarray) -> None:
        self.batch.state[:] = state
        self.ctrl[:] = ctrl
        start = time.perf_counter()
        self.batch.step(nstep=self.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self.seconds += time.perf_counter() - start
        self.steps += len(state)
        self.after[j] = np.concatenate([self.qpos, self.qvel], axis=1)
        self.contacts.append(float(np.mean(self.ncon)))
        self.iterations.append(float(np.mean(self.niter[:, 0])))


def compare(variants: dict[str, Variant], states, ctrls, rounds: int, nq: int) -> dict:
    for _ in range(rounds):
        for k in range(0, len(states), 5):  # blocks of 5 states, each variant in turn
            for variant in variants.values():
                for j in range(k, min(k + 5, len(states))):
                    variant.step(j, states[j], ctrls[j])
    base = variants["default"]
    out = {}
    for name, v in variants.items():
        diff = np.abs(np.array([v.after[j] - base.after[j] for j in sorted(v.after)]))
        rate = v.steps / v.seconds
        out[name] = {"env_steps_per_s": round(rate, 1),
                     "speed": round(rate / (base.steps / base.seconds), 3),
                     "contacts": round(float(np.mean(v.contacts)), 2),
                     "solver_iterations": round(float(np.mean(v.iterations)), 2),
                     "max_dq": float(f"{diff[..., :nq].max():.2e}"),
                     "max_dv": float(f"{diff[..., nq:].max():.2e}")}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", help="run or stage directory whose policy walks (default: "
                        "small random actions)")
    parser.add_argument("--episodes", type=int, default=11, help="episodes per task")
    parser.add_argument("--steps", type=int, default=330, help="control steps recorded")
    parser.add_argument("--rounds", type=int, default=3, help="passes over the states")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.steps <= 33:
        parser.error(f"--steps must be > 33 (the first 30 are not kept), got {args.steps}")

    torch.set_num_threads(1)
    if args.run:
        policy, train = load_policy(args.run)
        env_config = dataclasses.replace(train.env_config, terrain_params={})
    else:
        policy, env_config = None, EnvConfig()
    models, states, ctrls = record(env_config, policy, args.episodes, args.steps, args.seed)
    nq, substeps = models[0].nq, env_config.substeps

    solver = {name: Variant([with_options(m, o) for m in models], args.threads, substeps)
              for name, o in SOLVER_VARIANTS.items()}
    flat = slice(0, args.episodes)  # the first task's rows
    grounds = {"default": Variant(models[flat], args.threads, substeps)}
    for kind in ("hfield_dx_x2", "plane", "boxes_64"):
        ground = ground_variant(kind, env_config.grid, models[0].opt.timestep)
        grounds[kind] = Variant([ground] * args.episodes, args.threads, substeps)
    result = {
        "solver": compare(solver, states, ctrls, args.rounds, nq),
        "ground_flat": compare(grounds, states[:, flat], ctrls[:, flat], args.rounds, nq),
        "policy": args.run or "random", "states": int(states.shape[0]),
        "envs": int(states.shape[1]), "substeps": substeps, "threads": args.threads,
        "rounds": args.rounds, "mujoco": mujoco.__version__,
    }
    emit(result, args.json)


if __name__ == "__main__":
    main()
