"""Every upgrade of what an older plaid wrote: configs, checkpoints and results.

A file that an earlier version wrote is read through one of these functions, so that it means
today what it meant when it was written. Each names what it upgrades and since when; nothing
else in the package guesses at old formats. The functions take and return plain data (dicts
and lists as they were read from YAML, JSON or a checkpoint), and this module imports nothing
from plaid: :mod:`plaid.config` reads the fields that moved through it.

What a change of format does to an existing experiment directory is in CHANGELOG.md.
"""

from __future__ import annotations

from typing import Any

TRAIN_WRITTEN_BEFORE: dict[str, object] = {"eval_terrains": "fixed"}
"""Training-config fields added since runs were first written, with the value that does what a
run written before the field did: a run's saved config that lacks one is read with it, so that
it resumes (and loads) as it started."""


ENV_FIELDS_MOVED: dict[str, str] = {
    "stall_seconds": "training.stall_seconds",
    "stall_distance": "training.stall_distance",
    "sink_depth": "training.sink_depth",
    "curriculum": "training.curriculum",
    "train_terrains": "training.terrains",
    "reward.speed_gate": "training.speed_gate",
    "reward.train_weights": "training.reward_weights",
    "reward.foothold": "training.foothold",
}
"""Env fields that moved, old dotted name -> new, both under ``env``: the training-only shaping
became one section, ``env.training`` (``plaid.task.shaping``). A config, saved or written by a
user, that names a field the old way is read the new way (:func:`move_fields`)."""


class MovedFieldError(ValueError):
    """A config that names one field both the old way and the new way."""


def _pop(data: dict, dotted: str) -> tuple[dict, object]:
    """``data`` without the value at ``dotted`` (copied along the path, not changed in place),
    and that value (``_ABSENT`` when there is none)."""
    head, _, rest = dotted.partition(".")
    if head not in data:
        return data, _ABSENT
    if not rest:
        out = dict(data)
        return out, out.pop(head)
    if not isinstance(data[head], dict):
        return data, _ABSENT
    inner, value = _pop(data[head], rest)
    return ({**data, head: inner} if value is not _ABSENT else data), value


def _put(data: dict, dotted: str, value: object) -> dict:
    """``data`` (copied along the path) with ``value`` at ``dotted``."""
    head, _, rest = dotted.partition(".")
    if not rest:
        return {**data, head: value}
    inner = data.get(head)
    return {**data, head: _put(inner if isinstance(inner, dict) else {}, rest, value)}


_ABSENT = object()


def move_fields(data: dict, moved: dict[str, str], where: str = "") -> dict:
    """``data`` (a config section as plain data) with each field named the old way of
    ``moved`` (old dotted name -> new) under its new name; ``data`` itself is not changed. A
    field named both ways raises :class:`MovedFieldError`, naming both (after ``where``, the
    section's own dotted name, when given)."""
    prefix = f"{where}." if where else ""
    for old, new in moved.items():
        data, value = _pop(data, old)
        if value is _ABSENT:
            continue
        if _pop(data, new)[1] is not _ABSENT:
            raise MovedFieldError(f"{prefix}{old} and {prefix}{new} are both given: {old} is "
                                  f"the old name of {new}; give only {prefix}{new}")
        data = _put(data, new, value)
    return data


def moved_path(parts: list[str], moved: dict[str, str]) -> list[str]:
    """A dotted path into a config section, as its parts, with an old name's prefix (a key of
    ``moved``) replaced by the new name: ``env.curriculum.enabled`` is
    ``env.training.curriculum.enabled``."""
    for old, new in moved.items():
        head = old.split(".")
        if parts[:len(head)] == head:
            return new.split(".") + parts[len(head):]
    return parts


def upgrade_train_config(data: dict) -> dict:
    """A saved run's config dict (``config.yaml``, a checkpoint's ``trainer.config``) as today's
    plaid writes it: the fields it predates filled in with :data:`TRAIN_WRITTEN_BEFORE`'s
    values, and the env's fields that moved (:data:`ENV_FIELDS_MOVED`) under their new names."""
    data = {**TRAIN_WRITTEN_BEFORE, **data}
    if isinstance(data.get("env"), dict):
        data["env"] = move_fields(data["env"], ENV_FIELDS_MOVED, "env")
    return data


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
    """A checkpoint's env state with the terrain of each env's current profile under
    ``profile_terrains`` (older plaids wrote ``kinds``), and what they did not save marked as
    missing: no ``ended`` flags (every env
    mid-episode), no ``ground_centres`` (boxes are laid around each root), no ``obs`` (the
    env observes its restored state) and no ``profile_segments`` (no profile has pieces of
    other terrains: plaid saved none before ``mixed`` was distilled on). The env fills in what
    the ``None`` values stand for."""
    state = move_fields(state, {"kinds": "profile_terrains"})
    return {"ended": None, "ground_centres": None, "obs": None, "profile_segments": None,
            **state}


def upgrade_manifest_stage(entry: Any) -> Any:
    """A stage of ``grid.json``'s chains with ``role``, which older plaids wrote as ``kind``:
    how the stage learns (rl, tl, multitask, distill)."""
    if isinstance(entry, dict) and "role" not in entry and "kind" in entry:
        entry = {("role" if k == "kind" else k): v for k, v in entry.items()}
    return entry
