"""Every upgrade of what an older plaid wrote: configs, checkpoints and results.

A file that an earlier version wrote is read through one of these functions, so that it means
today what it meant when it was written. Each names what it upgrades and since when; nothing
else in the package guesses at old formats. The functions take and return plain data (dicts
and lists as they were read from YAML, JSON or a checkpoint), so that this module imports
nothing from plaid above :mod:`plaid.config`.

What a change of format does to an existing experiment directory is in CHANGELOG.md.
"""

from __future__ import annotations

from typing import Any

TRAIN_WRITTEN_BEFORE: dict[str, object] = {"eval_terrains": "fixed"}
"""Training-config fields added since runs were first written, with the value that does what a
run written before the field did: a run's saved config that lacks one is read with it, so that
it resumes (and loads) as it started."""


def upgrade_train_config(data: dict) -> dict:
    """A saved run's config dict (``config.yaml``, a checkpoint's ``trainer.config``) with the
    fields it predates filled in with :data:`TRAIN_WRITTEN_BEFORE`'s values."""
    return {**TRAIN_WRITTEN_BEFORE, **data}


def upgrade_trainer_state(state: dict, stop_success: float, stop_patience: int) -> dict:
    """A checkpoint's ``trainer`` counters as today's trainer keeps them.

    * ``recent_success`` (the success of the last ``stop_patience`` evaluations) replaced the
      count ``learned_streak`` of evaluations in a row at ``stop_success``: a streak of ``n``
      reads as ``min(n, stop_patience)`` evaluations at the bar.
    * ``evaluations`` (the next training evaluation's index, for ``eval_terrains: fresh``)
      was not counted before: 0."""
    state = dict(state)
    if "recent_success" not in state:
        streak = min(int(state.get("learned_streak", 0)), stop_patience)
        state["recent_success"] = [stop_success] * streak
    state.setdefault("evaluations", 0)
    state.setdefault("last_eval", None)
    return state


def stage_minutes(result: dict) -> float:
    """Minutes a finished stage took: training and its evaluations over all the sessions it ran
    in, and the scoring (``result.json`` written before ``total_minutes`` existed: its last
    session's ``wall_minutes``)."""
    return float(result.get("total_minutes", result["wall_minutes"]))


def upgrade_env_state(state: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint's env state with what older plaids did not save marked as missing: no
    ``ended`` flags (every env mid-episode), no ``ground_centres`` (boxes are laid around each
    root) and no ``obs`` (the env observes its restored state). The env fills in what the
    ``None`` values stand for."""
    return {"ended": None, "ground_centres": None, "obs": None, **state}


def upgrade_manifest_stage(entry: Any) -> Any:
    """A stage of ``grid.json``'s chains with ``role``, which older plaids wrote as ``kind``:
    how the stage learns (rl, tl, multitask, distill)."""
    if isinstance(entry, dict) and "role" not in entry and "kind" in entry:
        entry = {("role" if k == "kind" else k): v for k, v in entry.items()}
    return entry
