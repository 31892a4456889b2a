"""A trained policy rendered on a terrain: one scored episode as an animation and a gait strip.

Used by ``plaid render RUN``, ``plaid demo`` and ``plaid run`` (the final policy on mixed
terrain); it sits below the CLI and the experiment commands, and imports neither.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from plaid.limits import check_animation
from plaid.outputs import check_outputs
from plaid.train.evaluate import Evaluator
from plaid.train.runner import load_policy
from plaid.viz.files import GIF_FPS, MP4_FPS, animation_files, gait_strip, save_animation
from plaid.viz.render import SideView


def render_policy(source, task: str | None, out: Path, seconds: float = 4.0, fmt: str = "gif",
                  seed: int = 0, width: int = 480, stem: str | None = None,
                  force: bool = False) -> dict:
    """Render a run's (or checkpoint's) policy on one terrain: an animation and a gait strip
    (``<stem>.<fmt>`` and ``<stem>_strip.png``, stem ``policy_<task>`` by default), over
    existing files only where plaid wrote them or with ``force``
    (:func:`plaid.outputs.check_outputs`). Returns the paths written and the episode's score
    and fall."""
    check_animation(seconds, GIF_FPS if fmt == "gif" else MP4_FPS, width, width * 9 // 16)
    act, config = load_policy(source)
    task = task or config.task
    stem = stem or f"policy_{task}"
    files = animation_files(out, stem, fmt)
    check_outputs(files.values(), force)
    evaluator = Evaluator(config.env_config, task, episodes=1, seconds=seconds, seed=seed)
    result = evaluator(act, record=True)
    qpos, profile = result["trajectory"][0], result["profiles"][0]
    model = evaluator.env.models[0]
    view = SideView(model, width=width, height=width * 9 // 16)
    if fmt == "gif":  # GIF delays are whole centiseconds: resample 30 Hz to 25 fps
        qpos = qpos[np.round(np.arange(0, len(qpos), 30 / 25)).astype(int).clip(0, len(qpos) - 1)]
    frames = view.frames(qpos, profile)
    out.mkdir(parents=True, exist_ok=True)
    written = {
        "animation": save_animation(frames, files["animation"],
                                    fps=GIF_FPS if fmt == "gif" else MP4_FPS),
        "strip": gait_strip(qpos, profile, model, files["strip"]),
    }
    return {"task": task, "written": written, "score": result["score"],
            "fell": bool(result["fall_rate"])}
