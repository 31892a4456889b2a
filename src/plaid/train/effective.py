"""What a training config computes: its *effective config*, the one thing a stage key hashes.

Two configs with the same effective config train the same numbers, and two that differ in it
do not, so an experiment shares a stage only where it computes the same thing and never keeps
a stage whose computation changed. :func:`effective_config` is ``config`` as a dict with:

* ``update_dtype: auto`` resolved to the dtype it means on this CPU (:func:`resolved`): float32
  updates and bfloat16 updates are different computations, so they have different keys;
* only the learner section that the run's algorithm reads (``ppo``, ``ptd`` or ``distill``),
  and the algorithm under its canonical name (``cacla`` is ``ptd``);
* neither the fields that change how fast a run goes (:data:`RUNTIME_FIELDS`), nor those that
  mean nothing at another field's value (:data:`UNUSED_WHEN`);
* nor the fields at their neutral value (:data:`NEUTRAL`): a field added to plaid with a
  neutral default leaves every earlier key as it was.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from plaid.config import to_dict
from plaid.train.config import ALGO_ALIASES, RUNTIME_FIELDS, TrainConfig

LEARNER_SECTION: dict[str, str] = {"ppo": "ppo", "ptd": "ptd", "distill": "distill"}
"""The config section each (canonical) algorithm reads; the others mean nothing to it."""

NEUTRAL: dict[str, Any] = {
    "stop_rule": "streak",
    "ppo.policy_average": 0.0,
    "env.training.foothold": 0.0,
    "env.ground": "heightfield",
    "routed_tasks": [],
}
"""Dotted field -> the value at which it computes what plaid computed before the field existed.
A field declared here at that value is left out of the effective config. A new field whose
default changes nothing goes here, with that default, so that it changes no key."""

UNUSED_WHEN: dict[str, tuple[str, Any]] = {
    "env.ground_boxes": ("env.ground", "heightfield"),
    "clip_init_epochs": ("clip_init_steps", 0),
}
"""Dotted field -> (another field, its value) at which the first is never read: a height-field
ground lays no boxes, and without a clip fit there are no clip-fit epochs."""


def canonical_algo(algo: str) -> str:
    """``algo`` under its canonical name (:data:`ALGO_ALIASES`)."""
    return ALGO_ALIASES.get(algo, algo)


def resolved(config: TrainConfig) -> TrainConfig:
    """``config`` with ``ppo.update_dtype`` and ``distill.update_dtype`` of ``"auto"`` replaced
    by the dtype they mean on this CPU (:func:`plaid.algos.base.resolve_update_dtype`: bfloat16
    where the CPU multiplies bfloat16 natively, float32 elsewhere). Without ``auto`` in either,
    ``config`` itself (and torch is not imported)."""
    learners = {name: getattr(config, name) for name in ("ppo", "distill")}
    if all(learner.update_dtype != "auto" for learner in learners.values()):
        return config
    from plaid.algos.base import resolve_update_dtype

    return dataclasses.replace(config, **{
        name: dataclasses.replace(learner, update_dtype=resolve_update_dtype(learner.update_dtype))
        for name, learner in learners.items()})


def _get(data: dict, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return _MISSING
        data = data[part]
    return data


def _drop(data: dict, dotted: str) -> None:
    *parents, name = dotted.split(".")
    for part in parents:
        data = data[part]
    del data[name]


_MISSING = object()


def effective_config(config: TrainConfig) -> dict[str, Any]:
    """What ``config`` computes, as a dict (see the module's docstring). ``init`` and
    ``experts`` are left as paths: a stage key replaces them with its upstream stages' keys."""
    data = to_dict(resolved(config))
    for name in RUNTIME_FIELDS:
        data.pop(name, None)
    data["algo"] = canonical_algo(data["algo"])
    for algo, section in LEARNER_SECTION.items():
        if algo != data["algo"]:
            data.pop(section, None)
    unused = [f for f, (other, value) in UNUSED_WHEN.items() if _get(data, other) == value]
    neutral = [f for f, value in NEUTRAL.items() if _get(data, f) == value]
    for dotted in unused + neutral:
        if _get(data, dotted) is not _MISSING:
            _drop(data, dotted)
    return data
