"""``plaid demo``: a first look. The terrain gallery, the reference walk on flat and mixed
terrain, and PPO learning to walk on flat, scored over 100 s episodes and rendered.

    summary = demo(Path("out/demo"), seed=0, train_steps=307_200)   # {"outputs": ..., ...}

Each step prints a line as it starts and ends; :func:`demo` returns the summary that the
command prints last, as a JSON line.
"""

from __future__ import annotations

import time
from pathlib import Path

from plaid.io import set_aside


def _training_config(seed: int, steps: int):
    """The default PPO on flat for ``steps``, scored on 10 episodes at the end; ``ValueError``
    for a budget below one update."""
    import dataclasses

    from plaid.train.config import TrainConfig

    config = dataclasses.replace(TrainConfig(), seed=seed, total_steps=steps, eval_every=0,
                                 eval_episodes=10)
    config.check_budget()
    return config


def _demo_training(out: Path, seed: int, steps: int, results: dict) -> dict[str, Path]:
    """Train the default PPO on flat for ``steps``, score it over 100 s episodes, render it."""
    from plaid.train.runner import Trainer
    from plaid.viz.policy import render_policy

    run_dir = out / "flat_run"
    config = _training_config(seed, steps)
    aside = set_aside(run_dir)
    if aside is not None:
        print(f"    moved the earlier demo's run in {run_dir} to {aside}", flush=True)
    summary = Trainer(config, run_dir).run(progress=True)
    results["flat"] = {"score": round(summary["score"], 4), "fall_rate": summary["fall_rate"],
                       "env_steps": summary["steps"], "training_minutes": summary["minutes"]}
    print(f"    scored {summary['score']:.3f} over 10 episodes of 100 s "
          f"(fall rate {summary['fall_rate']:.1f}) after {summary['steps']:,} env steps",
          flush=True)
    render_policy(run_dir, "flat", out, seconds=5.0, seed=seed, force=True)  # checked by demo()
    return {"run": run_dir, "policy_animation": out / "policy_flat.gif",
            "policy_strip": out / "policy_flat_strip.png"}


def demo(out: Path, seed: int = 0, train_steps: int = 307_200, force: bool = False) -> dict:
    """Write the demo's files into ``out``; ``train_steps`` 0 skips the training. Existing files
    are written over only where plaid wrote them, or with ``force``
    (:func:`plaid.outputs.check_outputs`, before any work). Returns the files written
    (``outputs``), the minutes taken and, when it trained, the learned walk's scores
    (``trained``)."""
    from plaid.outputs import check_outputs
    from plaid.viz.files import animation_files, render_reference, terrain_gallery

    if train_steps > 0:
        _training_config(seed, train_steps)  # a budget below one update: refused before work

    walks = [f"reference_{task}" for task in ("flat", "mixed")] + ["policy_flat"] * (
        train_steps > 0)
    check_outputs([out / "terrains.png", *(p for stem in walks
                                           for p in animation_files(out, stem, "gif").values())],
                  force)

    start = time.perf_counter()
    outputs: dict[str, str] = {}
    results: dict[str, dict] = {}
    steps = [
        ("terrain gallery", lambda: {"gallery": terrain_gallery(out / "terrains.png",
                                                                seed=seed)}),
        ("reference walk on flat", lambda: render_reference("flat", out, seed=seed, force=True)),
        ("reference walk on mixed", lambda: render_reference("mixed", out, seed=seed,
                                                             force=True)),
    ]
    if train_steps > 0:
        steps.append((f"PPO on flat for {train_steps:,} env steps",
                      lambda: _demo_training(out, seed, train_steps, results)))
    for i, (label, step) in enumerate(steps, 1):
        t = time.perf_counter()
        print(f"[{i}/{len(steps)}] {label} ...", flush=True)
        written = step()
        key = label.split(" on ")[-1].split()[0] if " on " in label else None
        for name, path in written.items():
            outputs[f"{name}_{key}" if key else name] = str(path)
        print(f"[{i}/{len(steps)}] {label}: done in {time.perf_counter() - t:.1f} s", flush=True)
    print("wrote:")
    for name, path in outputs.items():
        print(f"  {name}: {path}")
    minutes = (time.perf_counter() - start) / 60.0
    summary = {"outputs": outputs, "minutes": round(minutes, 3)}
    if results:
        summary["trained"] = results
    return summary
