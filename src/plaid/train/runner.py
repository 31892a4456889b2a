"""The trainer: one rollout loop for every learner, with evaluation, checkpoints and logs.

    trainer = Trainer(TrainConfig(task="flat"), "runs/flat")
    summary = trainer.run()

A run directory holds ``config.yaml``, ``progress.csv`` (a row per update), ``eval.csv`` (a row
per evaluation), ``tb/`` (TensorBoard) and ``checkpoints/{latest,best}.pt``. ``latest`` is
written every ``checkpoint_every`` env steps and at the end, with everything needed to continue
exactly (weights, optimiser, normalisers, env state, random generators, counters):
``Trainer(..., resume=True)`` continues a killed run where its last checkpoint stopped, and the
result is the same as if it had never stopped.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from plaid.compat import upgrade_train_config
from plaid.config import differences, dump_yaml, to_dict
from plaid.envs.vector import BipedVectorEnv
from plaid.io import atomic_write_text, remove_stale_temps
from plaid.networks import build_policy, build_value
from plaid.runtime import SignalGuard, torch_threads
from plaid.task.reward import TERMS
from plaid.train.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from plaid.train.clip_init import fit_to_clip
from plaid.train.config import (ALGOS, RUNTIME_FIELDS, TrainConfig,  # noqa: F401 (re-exported)
                                evaluation_seed)
from plaid.train.effective import resolved
from plaid.train.episodes import EpisodeStats
from plaid.train.evaluate import Evaluator
from plaid.train.loading import (load_networks, load_policy, module_of,  # noqa: F401 (re-exported)
                                 load_policy_module)
from plaid.train.learners import make_algorithm
from plaid.train.logger import RunLogger
from plaid.train.selection import StopRule, better
from plaid.train.state import TrainerState

CLIP_FIT = "clip_fit.json"
"""A run directory's record of its clip fit (``clip_init_steps``): errors before and after."""


class Trainer:
    def __init__(self, config: TrainConfig, out_dir: str | Path, resume: bool = False):
        config = resolved(config)  # "auto" as this CPU's dtype, in config.yaml too
        if not resume:
            config.check_budget()  # a run that would learn nothing is refused before any work
        self.config = config
        self.out_dir = Path(out_dir)
        self.ckpt_dir = self.out_dir / "checkpoints"
        torch.set_num_threads(config.torch_threads)
        torch.manual_seed(config.seed)
        env_cfg = config.env_config
        self.env = BipedVectorEnv(config.num_envs, env_cfg,
                                  terrains_per_env=config.env_tasks() if config.tasks else None,
                                  num_threads=config.physics_threads, seed=config.seed)
        for which in ("latest.pt", "best.pt"):  # a killed run's half-written checkpoints
            remove_stale_temps(self.ckpt_dir, which)
        latest = self.ckpt_dir / "latest.pt"
        clip_fit = None
        data = load_checkpoint(latest, require=("trainer", "algo", "env", "rng",
                                                "policy_spec", "value_spec")) if resume else None
        if data is not None:  # the weights come from the checkpoint: only the shapes matter
            policy = module_of(data, "policy_spec", latest)
            value = module_of(data, "value_spec", latest)
        elif config.init:
            policy, value, _ = load_networks(config.init, config.net.kind, config.env,
                                             config.net)
            if config.init_min_std > 0 and hasattr(policy, "log_std"):
                with torch.no_grad():  # explore at least this much from the start
                    policy.log_std.clamp_(min=math.log(config.init_min_std))
        else:
            policy, value = build_policy(config.net), build_value(config.net)
            if config.clip_init_steps:  # a fresh policy, started at the clip
                clip_fit = fit_to_clip(policy, value, self.env, config.clip_init_steps,
                                       config.clip_init_epochs, config.seed)
        self.algo = make_algorithm(config, policy, value)
        if config.routed_tasks:  # each state labelled by the expert of the ground under it
            self.algo.router = self.env.terrains_under_roots
        # every task's evaluation episodes in one pass
        self.evaluator = Evaluator(env_cfg, config.all_tasks, config.eval_episodes,
                                   config.eval_seconds, config.eval_seed,
                                   config.physics_threads, config.success_fraction) \
            if config.eval_episodes else None
        self.state = TrainerState.start(config)
        self.stopping = StopRule.of(config)
        self.episode_stats = EpisodeStats()
        resume_step = None
        if data is not None:
            changed = [k for k in differences(upgrade_train_config(data["trainer"]["config"]),
                                              to_dict(config))
                       if k not in RUNTIME_FIELDS]
            if changed:
                raise CheckpointError(f"{latest} was written with a different config "
                                      f"(fields {', '.join(changed)} differ); resume with the "
                                      f"run's own config")
            self.algo.load_state_dict(data["algo"])
            self.obs = self.env.set_state(data["env"])
            self.state = TrainerState.from_dict(data["trainer"], config)
            torch.set_rng_state(data["rng"]["torch"])
            resume_step = self.state.steps
        else:
            self.obs, _ = self.env.reset(seed=config.seed)
            self.out_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_text(self.out_dir / "config.yaml", dump_yaml(to_dict(config)))
            if clip_fit is not None:
                atomic_write_text(self.out_dir / CLIP_FIT, json.dumps(clip_fit) + "\n")
        self.logger = RunLogger(self.out_dir, resume_step)

    # --- the loop ------------------------------------------------------------------------------

    @property
    def learned(self) -> bool:
        """The stopping rule has fired: the last ``stop_patience`` evaluations reached
        ``stop_success``, each of them (``stop_rule: streak``) or together (``pooled``; for
        ``confirm`` they are one policy's evaluation and its repeats)."""
        return self.stopping.learned(self.state.recent_success)

    def _budget_left(self) -> bool:
        c, s = self.config, self.state
        if s.steps >= c.total_steps or self.learned:
            return False
        return not (c.minutes and s.train_seconds >= 60.0 * c.minutes)

    def run(self, progress: bool = True, stop_when=None) -> dict[str, Any]:
        """Train until the budget is spent, or until ``stop_when(eval_result)`` is true after an
        evaluation. Returns :meth:`summary`.

        SIGINT or SIGTERM stops the run at the end of the update in progress (a second signal
        stops it at once, saving nothing): the ``latest`` checkpoint is written there, and
        :class:`Interrupted` is raised, so that a resume continues where it stopped (bit for bit
        with one torch thread; see the README)."""
        bar = _progress_bar(self.config.total_steps, self.state.steps) if progress else None
        try:
            # PyTorch's second thread would spin against mujoco.batch's threads while the env
            # steps (measured: the env ran 20 % slower); it helps the update (_train)
            with torch_threads(1), SignalGuard(named=False) as stop:
                self._train(bar, stop, stop_when)
        finally:
            if bar is not None:
                bar.close()
            self.logger.close()
        return self.summary()

    def _train(self, bar, stop: SignalGuard, stop_when) -> None:
        """The loop of :meth:`run`: rollouts, updates, evaluations and checkpoints until the
        budget is spent, ``stop_when`` is true, or a signal (``stop``) asks for a stop."""
        s = self.state
        env, algo = self.env, self.algo
        obs = self.obs
        chunk_start = time.perf_counter()
        saved_at = time.monotonic()
        while self._budget_left():
            actions = algo.act(obs)
            obs, reward, terminated, truncated, info = env.step(actions)
            algo.process_env_step(obs, reward, terminated, truncated, info)
            self.episode_stats.add(reward, info)
            s.steps += self.config.num_envs
            if not algo.ready():
                continue
            with torch_threads(self.config.torch_threads):
                stats = algo.update()
            s.updates += 1
            now = time.perf_counter()
            s.train_seconds += now - chunk_start
            row = {"steps": s.steps, "updates": s.updates,
                   "minutes": s.train_seconds / 60.0,
                   "steps_per_s": s.steps / max(s.train_seconds, 1e-9)}
            row.update(self.episode_stats.pop())
            row.update(stats)
            self.logger.log(row)
            if bar is not None:
                bar.update(s.steps - bar.n)
                bar.set_postfix(sps=f"{row['steps_per_s']:.0f}",
                                reward=f"{row.get('reward', 0):.3f}",
                                success="-" if s.last_eval is None
                                else f"{s.last_eval['success']:.2f}",
                                score="-" if s.last_eval is None
                                else f"{s.last_eval['score']:.3f}")
            self.obs = obs
            if s.next_eval is not None and s.steps >= s.next_eval:
                result = self._evaluate()
                s.next_eval += self.config.eval_every
                if stop_when is not None and stop_when(result):
                    break
            seconds = self.config.checkpoint_seconds
            if s.steps >= s.next_checkpoint or (
                    seconds and time.monotonic() - saved_at >= seconds):
                self._save("latest")
                saved_at = time.monotonic()
                while s.next_checkpoint <= s.steps:
                    s.next_checkpoint += self.config.checkpoint_every
            if stop.signal is not None:
                self._save("latest")
                raise Interrupted(stop.signal, s.steps, self.out_dir)
            chunk_start = time.perf_counter()
        self.obs = obs
        if self.evaluator is None:  # no evaluations: the final weights are the best
            self._save("best")
        elif s.last_eval is None or s.last_eval["steps"] != s.steps:
            self._evaluate()
        self._save("latest")

    def _evaluate(self) -> dict:
        s = self.state
        policy = self.algo.policy.as_numpy()
        result = self._evaluate_policy(policy)
        s.recent_success = self.stopping.after(s.recent_success, result["success"])
        for _ in range(self.stopping.repeats(result["success"])):  # confirm: the same weights
            again = self._evaluate_policy(policy, repeat=True)
            s.recent_success.append(float(again["success"]))
        if better((result["success"], result["score"]), (s.best_success, s.best_score)):
            s.best_success, s.best_score = result["success"], result["score"]
            self._save("best")
        return result

    def _evaluate_policy(self, policy, repeat: bool = False) -> dict:
        """One training evaluation of ``policy`` on the next evaluation's terrains, logged
        (``repeat``: it repeats the one before, for ``stop_rule: confirm``)."""
        start = time.perf_counter()
        c, s = self.config, self.state
        seed = evaluation_seed(c.eval_seed, s.evaluations) if c.eval_terrains == "fresh" \
            else c.eval_seed
        results = self.evaluator.evaluate(policy, seed=seed)
        s.evaluations += 1
        if len(results) == 1:
            result = next(iter(results.values()))
        else:  # the mean over tasks, and each task's own numbers
            result = {"task": ",".join(results), "episodes": self.config.eval_episodes}
            for key in ("success", "score", "fall_rate", "distance", "speed", "seconds"):
                result[key] = float(np.mean([r[key] for r in results.values()]))
                for task, r in results.items():
                    result[f"{key}_{task}"] = r[key]
            result["terms"] = {k: float(np.mean([r["terms"][k] for r in results.values()]))
                               for k in TERMS}
        s.eval_seconds += time.perf_counter() - start
        result["steps"] = s.steps
        result["minutes"] = s.train_seconds / 60.0
        result["seed"] = seed
        if c.stop_rule == "confirm":  # which rows of eval.csv repeat the one before
            result["repeat"] = int(repeat)
        if not repeat:
            s.last_eval = result
        row = {k: v for k, v in result.items() if isinstance(v, (int, float))}
        row.update({f"term_{k}": v for k, v in result["terms"].items()})
        self.logger.log(row, stream="eval")
        return result

    # --- persistence ---------------------------------------------------------------------------

    def _save(self, which: str) -> Path:
        c = self.config
        payload = {
            "which": which,
            "policy_spec": self.algo.policy.spec(),
            "value_spec": self.algo.value.spec(),
            "algo_name": c.algo,
            "algo": self.algo.state_dict(),
            "env": self.env.get_state(),
            "rng": {"torch": torch.get_rng_state()},
            "trainer": {"config": to_dict(c), **self.state.to_dict()},
        }
        return save_checkpoint(self.ckpt_dir / f"{which}.pt", payload)

    def summary(self) -> dict[str, Any]:
        s = self.state
        ev = s.last_eval or {}
        return {
            "task": ",".join(self.config.all_tasks),
            "algo": self.config.algo,
            "steps": s.steps,
            "updates": s.updates,
            "minutes": round(s.train_seconds / 60.0, 3),
            "eval_minutes": round(s.eval_seconds / 60.0, 3),
            "steps_per_s": round(s.steps / max(s.train_seconds, 1e-9), 1),
            "success": ev.get("success"),
            "distance": ev.get("distance"),
            "fall_rate": ev.get("fall_rate"),
            "score": ev.get("score"),
            # None before any evaluation (the state's -inf, which JSON cannot hold)
            "best_success": s.best_success if math.isfinite(s.best_success) else None,
            "best_score": s.best_score if math.isfinite(s.best_score) else None,
            "stopped": "learned" if self.learned else "budget",
            "run": str(self.out_dir),
            **self.clip_fit(),
        }

    def clip_fit(self) -> dict[str, Any]:
        """The clip fit's errors (``clip_init_steps``), from the run directory; {} without."""
        path = self.out_dir / CLIP_FIT
        return json.loads(path.read_text()) if path.is_file() else {}


class Interrupted(KeyboardInterrupt):
    """A run stopped by SIGINT or SIGTERM after writing its ``latest`` checkpoint.

    A ``KeyboardInterrupt``, so that code which reports a stage's ordinary errors and goes on
    (the experiment grid) lets it through and stops."""

    def __init__(self, signal_name: str, steps: int, out_dir: Path):
        self.signal_name = signal_name
        super().__init__(f"stopped by {signal_name} at {steps:,} env steps; the latest "
                         f"checkpoint in {out_dir} holds everything to continue from there")
        self.signal_name, self.steps, self.out_dir = signal_name, steps, out_dir

    def __reduce__(self):  # a stage's worker process sends it back to the grid
        return type(self), (self.signal_name, self.steps, self.out_dir)


def _progress_bar(total: int, initial: int):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, dynamic_ncols=True)
