"""One biped as a plain Gymnasium env, registered as ``plaid/Biped-<terrain>-v0``.

It is the vector env with one member: the same physics, observation, reward and terminations.
Use :class:`plaid.envs.vector.BipedVectorEnv` for training; this is for tools that expect a
``gymnasium.Env`` (env checkers, wrappers, notebooks).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np

from plaid.envs.vector import BipedVectorEnv, EnvConfig


class BipedEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, terrain: str = "flat", config: EnvConfig | None = None,
                 render_mode: str | None = None, **overrides: Any):
        config = config or EnvConfig()
        config = dataclasses.replace(config, terrain=terrain, **overrides)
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
