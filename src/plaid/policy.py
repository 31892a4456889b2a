"""A trained policy from Python: ``plaid.Policy.load(run)``, then ``policy.predict(obs)``.

A run directory (or a checkpoint file) holds the policy's weights and the config it was trained
with, and the config matters: a policy trained on residual actions (the trainer's default) acts
in offsets from the reference walk, so the same numbers in an env of absolute actions
(``EnvConfig``'s default) drive another controller. :meth:`Policy.make_env` and
:meth:`Policy.make_vector_env` build envs in the policy's own action mode and physics::

    import plaid

    policy = plaid.Policy.load("runs/flat")          # checkpoints/best.pt
    env = policy.make_env("steps")                   # a gymnasium.Env, as it is measured
    obs, _ = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(policy.predict(obs))
    policy.evaluate("steps", episodes=10)            # what ``plaid eval`` prints

Loading never runs code from the file (``torch.load(weights_only=True)``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv, make_vector_env
from plaid.task.observations import OBS_SIZE
from plaid.train.runner import TrainConfig, load_policy


class Policy:
    """The deterministic (mean) action of a trained policy, with the config it was trained
    with. Make one with :meth:`load`."""

    def __init__(self, act: Callable[[np.ndarray], np.ndarray], config: TrainConfig,
                 source: str | Path):
        self._act = act
        self.config = config
        """The :class:`~plaid.train.runner.TrainConfig` the policy was trained with."""
        self.source = str(source)

    @classmethod
    def load(cls, source: str | Path, which: str = "best") -> "Policy":
        """The policy of a run directory (its ``checkpoints/<which>.pt``: ``best`` or
        ``latest``) or of a checkpoint file."""
        act, config = load_policy(source, which)
        return cls(act, config, source)

    @property
    def env_config(self) -> EnvConfig:
        """The env the policy was trained in (its action mode, physics, reward shaping)."""
        return self.config.env_config

    @property
    def task(self) -> str:
        """The task it was trained on: the first of :attr:`tasks`."""
        return self.config.task

    @property
    def tasks(self) -> tuple[str, ...]:
        """Every task it was trained on (several for a distillation or a MultiTasker run)."""
        return self.config.all_tasks

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The mean action, float32: ``(11,)`` for one observation ``(104,)``, ``(n, 11)`` for
        a batch ``(n, 104)``. A blind policy reads the first 54 numbers of each. Observations
        that are not finite numbers (NaN, inf, or anything that is not a number) are an
        error."""
        try:
            obs = np.asarray(obs, dtype=np.float32)
        except (TypeError, ValueError) as err:
            raise ValueError(f"observations must be numbers: {err}") from None
        if obs.ndim not in (1, 2) or obs.shape[-1] != OBS_SIZE:
            raise ValueError(f"observations must be ({OBS_SIZE},) or (n, {OBS_SIZE}), got shape "
                             f"{obs.shape}")
        if not np.isfinite(obs).all():
            raise ValueError("observations must be finite numbers; got NaN or inf")
        return self._act(obs[None])[0] if obs.ndim == 1 else self._act(obs)

    __call__ = predict

    def _env_config(self, terrain: str | None, evaluation: bool) -> tuple[str, EnvConfig]:
        config = self.env_config.for_evaluation() if evaluation else self.env_config
        terrain = terrain or self.task
        return terrain, config.on_terrain(terrain)

    def make_env(self, terrain: str | None = None, evaluation: bool = True,
                 **kwargs: Any):
        """A ``gymnasium.Env`` of one biped on ``terrain`` (default the policy's task) in the
        policy's env: ``gym.make("plaid/Biped-<terrain>-v0", config=...)`` with the 100 s time
        limit for the paper's terrains, a :class:`~plaid.envs.single.BipedEnv` in
        ``TimeLimit`` for others. ``evaluation`` (default) drops the training-only rules (the
        curriculum, stall termination, reward shaping: ``EnvConfig.for_evaluation``), as every
        score is measured; ``kwargs`` go to ``gym.make`` (``render_mode``,
        ``max_episode_steps``)."""
        import gymnasium as gym

        from plaid.envs.single import MAX_EPISODE_STEPS
        from plaid.viz.env import make_biped_env

        terrain, config = self._env_config(terrain, evaluation)
        env_id = f"plaid/Biped-{terrain}-v0"
        if env_id in gym.registry:
            return gym.make(env_id, config=config, **kwargs)
        steps = kwargs.pop("max_episode_steps", MAX_EPISODE_STEPS)
        return gym.wrappers.TimeLimit(make_biped_env(terrain, config, **kwargs), steps)

    def make_vector_env(self, num_envs: int, terrain: str | None = None,
                        evaluation: bool = True, **kwargs: Any) -> BipedVectorEnv:
        """``num_envs`` bipeds on ``terrain`` in the policy's env (:meth:`make_env`'s
        ``terrain`` and ``evaluation``); ``kwargs`` go to
        :func:`~plaid.envs.vector.make_vector_env` (``seed``, ``autoreset``,
        ``max_episode_steps``, ``num_threads``)."""
        terrain, config = self._env_config(terrain, evaluation)
        return make_vector_env(num_envs, terrain, config, **kwargs)

    def evaluate(self, task: str | None = None, episodes: int = 10, seconds: float = 100.0,
                 seed: int = 1000) -> dict[str, Any]:
        """``plaid eval``'s measures on ``task`` (default the policy's): success, falls and
        their 95 % intervals, distance, speed and the paper's score, on ``episodes`` fixed
        terrains of ``seconds`` each (``seed`` draws them)."""
        from plaid.train.evaluate import Evaluator

        return Evaluator(self.env_config, task or self.task, episodes, seconds, seed)(self._act)

    def __repr__(self) -> str:
        return (f"Policy({self.source!r}, task={self.task!r}, "
                f"action_mode={self.env_config.action_mode!r})")
