"""One biped as a plain Gymnasium env, registered as ``plaid/Biped-<terrain>-v0``.

It is the vector env with one member: the same physics, observation, reward and terminations.
Use :class:`plaid.envs.vector.BipedVectorEnv` for training; this is for tools that expect a
``gymnasium.Env`` (env checkers, wrappers, notebooks).

The time limit is Gymnasium's: the registered spec has ``max_episode_steps`` (100 s at 30 Hz,
3000 steps), and ``gym.make`` wraps the env in ``TimeLimit``, which truncates the episode;
``gym.make(id, max_episode_steps=N)`` sets another. :class:`BipedEnv` made directly has no time
limit, like any Gymnasium env, so ``EnvConfig.episode_seconds`` is not used here (passing it as a
keyword is an error that says so). Running off the end of the terrain still truncates.

Rendering is not the env's: its frames come from a ``renderer`` attached by whoever makes it.
The registered ids' entry point, :func:`plaid.viz.env.make_biped_env`, attaches the side view
(``plaid.viz.render.SideView``), so ``gym.make(id, render_mode="rgb_array")`` renders.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import gymnasium as gym
import numpy as np

from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv

MAX_EPISODE_STEPS = EnvConfig().max_episode_steps
"""The registered time limit: the paper's 100 s episodes, in control steps."""

NO_TIME_LIMIT_SECONDS = 1e9
"""The inner vector env's episode length. BipedVectorEnv always ends episodes at
``episode_seconds``; here TimeLimit does, so the inner limit is set beyond any run (30 years)."""


class BipedEnv(gym.Env):
    """One biped on ``terrain`` (``plaid/Biped-<terrain>-v0``), in ``config`` (an
    :class:`EnvConfig`; its ``terrain`` is replaced by ``terrain``) with ``overrides`` of its
    fields. Observations ``(104,)`` float32, actions ``(11,)`` in [-1, 1]
    (docs/MODEL.md). ``render_mode="rgb_array"`` needs a ``renderer``: called once with the
    biped's ``MjModel``, it returns a view whose ``frame(qpos, profile)`` is an RGB frame
    (``plaid.viz.render.SideView``; ``gym.make`` attaches it).

    An episode that ends stays as it ended until :meth:`reset` (the inner vector env's
    ``autoreset=False``): ``render`` shows its last state, and ``reset`` draws the next
    terrain. ``reset(seed=s)`` gives the same terrains and starts for the same ``s``."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, terrain: str = "flat", config: EnvConfig | None = None,
                 render_mode: str | None = None,
                 renderer: Callable[[Any], Any] | None = None, **overrides: Any):
        if "episode_seconds" in overrides:
            raise ValueError("episode_seconds: the single env's time limit is Gymnasium's "
                             "TimeLimit; use gym.make(id, max_episode_steps=N), N = seconds x "
                             f"control_hz (default {MAX_EPISODE_STEPS})")
        if config is not None and not isinstance(config, EnvConfig):
            raise TypeError(f"config must be a plaid.envs.EnvConfig (or None for the "
                            f"defaults), got {type(config).__name__} {config!r}")
        config = config or EnvConfig()
        config = dataclasses.replace(config, terrain=terrain,
                                     episode_seconds=NO_TIME_LIMIT_SECONDS, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of "
                             f"{self.metadata['render_modes']}")
        if render_mode is not None and renderer is None:
            raise ValueError(f"render_mode {render_mode!r} needs a renderer: make the env with "
                             "gym.make or plaid.viz.env.make_biped_env (its entry point), or "
                             "pass renderer=plaid.viz.render.SideView")
        self.metadata = {**self.metadata, "render_fps": config.control_hz}
        self.render_mode = render_mode
        self._renderer = renderer
        self._view = None
        self._vec = BipedVectorEnv(1, config, autoreset=False)
        self.config = config
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space

    @property
    def physics_errors(self) -> int:
        """Physics failures since the last reset (each ends its episode)."""
        return self._vec.physics_errors

    @property
    def level(self) -> float:
        """The terrain's difficulty in [0, 1] (1 without the curriculum). With it, the level
        for the next episode is set when an episode ends in the env (a fall, a stall, the end
        of the terrain; not a cut by ``TimeLimit``, which the env does not see), and goes back
        to its start at a seeded reset."""
        return float(self._vec.levels[0])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"reset options must be a dict (or None), got {options!r}")
        if options:
            raise ValueError(f"BipedEnv.reset takes no options, got {sorted(options)}")
        super().reset(seed=seed)
        obs, _ = self._vec.reset(seed=seed)  # without a seed, its generators continue
        return obs[0], {}

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, "
                             f"got {action.shape}")
        obs, reward, terminated, truncated, info = self._vec.step(action[None])
        out = {k: (v[0] if isinstance(v, np.ndarray) and v.shape[:1] == (1,) else v)
               for k, v in info.items() if k not in ("ended_episode", "_ended_episode")}
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), out

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._view is None:
            self._view = self._renderer(self._vec.models[0])
        return self._view.frame(self._vec.qpos()[0], self._vec.profiles[0])

    def close(self):
        self._vec.close()
