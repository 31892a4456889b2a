"""One biped as a plain Gymnasium env, registered as ``plaid/Biped-<terrain>-v0``.

It is the vector env with one member: the same physics, observation, reward and terminations.
Use :class:`plaid.envs.vector.BipedVectorEnv` for training; this is for tools that expect a
``gymnasium.Env`` (env checkers, wrappers, notebooks).

The time limit is Gymnasium's: the registered spec has ``max_episode_steps`` (100 s at 30 Hz,
3000 steps), and ``gym.make`` wraps the env in ``TimeLimit``, which truncates the episode;
``gym.make(id, max_episode_steps=N)`` sets another. :class:`BipedEnv` made directly has no time
limit, like any Gymnasium env, so ``EnvConfig.episode_seconds`` is not used here (passing it as a
keyword is an error that says so). Running off the end of the terrain still truncates.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np

from plaid.envs.vector import BipedVectorEnv, EnvConfig

MAX_EPISODE_STEPS = EnvConfig().max_episode_steps
"""The registered time limit: the paper's 100 s episodes, in control steps."""

NO_TIME_LIMIT_SECONDS = 1e9
"""The inner vector env's episode length. BipedVectorEnv always ends episodes at
``episode_seconds``; here TimeLimit does, so the inner limit is set beyond any run (30 years)."""


class BipedEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, terrain: str = "flat", config: EnvConfig | None = None,
                 render_mode: str | None = None, **overrides: Any):
        if "episode_seconds" in overrides:
            raise ValueError("episode_seconds: the single env's time limit is Gymnasium's "
                             "TimeLimit; use gym.make(id, max_episode_steps=N), N = seconds x "
                             f"control_hz (default {MAX_EPISODE_STEPS})")
        config = config or EnvConfig()
        config = dataclasses.replace(config, terrain=terrain,
                                     episode_seconds=NO_TIME_LIMIT_SECONDS, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of "
                             f"{self.metadata['render_modes']}")
        self.render_mode = render_mode
        self._vec = BipedVectorEnv(1, config)
        self.config = config
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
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
               for k, v in info.items() if k not in ("final_obs", "_final_obs", "episode")}
        if terminated[0] or truncated[0]:
            # the vector env has already started the next episode: report the last state
            obs = info["final_obs"]
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), out

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from plaid.viz.render import SideView

        view = getattr(self, "_view", None) or SideView(self._vec.models[0])
        self._view = view
        return view.frame(self._vec.qpos()[0], self._vec.profiles[0])

    def close(self):
        self._vec.close()
