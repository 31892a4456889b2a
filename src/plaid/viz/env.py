"""The single biped env with its side view attached: the registered ids' entry point, so that
``gym.make("plaid/Biped-<terrain>-v0", render_mode="rgb_array")`` renders frames of
:class:`plaid.viz.render.SideView` (the env itself knows nothing of drawing)."""

from __future__ import annotations

from typing import Any

from plaid.envs.config import EnvConfig
from plaid.envs.single import BipedEnv


def make_biped_env(terrain: str = "flat", config: EnvConfig | None = None,
                   render_mode: str | None = None, **overrides: Any) -> BipedEnv:
    """A :class:`~plaid.envs.single.BipedEnv` (the same arguments) whose ``render`` draws the
    side view when ``render_mode`` is ``"rgb_array"`` (matplotlib is imported only then)."""
    renderer = None
    if render_mode is not None:
        from plaid.viz.render import SideView

        renderer = SideView
    return BipedEnv(terrain, config, render_mode=render_mode, renderer=renderer, **overrides)


make_biped_env.metadata = BipedEnv.metadata  # type: ignore[attr-defined]  (gym.make reads it)
