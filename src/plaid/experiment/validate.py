"""What a report may be built from: an experiment's own, valid data.

:func:`plaid.experiment.manifest.load_grid` reads ``grid.json`` and each stage's
``result.json`` through these checks, so that a crafted or damaged file is one clear error that
names it and the field, never a report that shows a success of 5, a fall rate of -1, NaN, or a
stage directory outside the experiment.

    stage_dir(Path("out/exp"), "stages/rl_flat-s0-24573d10fb", where)  # ok
    stage_dir(Path("out/exp"), "../../etc", where)                      # ValueError
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from plaid.limits import MAX_MINUTES

FRACTIONS = ("success", "fall_rate")
"""Fields of a task's scores that are fractions of episodes, in [0, 1]."""
NUMBERS = ("distance", "speed", "score", "score_std", "seconds")
"""Fields of a task's scores that are finite numbers."""
MINUTES = ("score_minutes", "total_minutes", "wall_minutes")
"""Fields of a ``result.json`` (and ``minutes`` of its summary) that are minutes."""
LISTS = {"scores": "number", "distances": "number", "successes": "bool", "falls": "bool"}
"""Per-episode lists of a task's scores, and what they hold."""


def read_json(path: Path) -> Any:
    """The data of the JSON file ``path``; ``ValueError`` naming it for an unreadable file,
    one that is not text, or malformed JSON. NaN and Infinity, which JSON does not have, are
    read as Python floats: :func:`check_result` refuses them where a report shows them."""
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as err:
        reason = "not a text file" if isinstance(err, UnicodeDecodeError) else err
        raise ValueError(f"{path}: cannot read it as JSON: {reason}") from None


def stage_dir(out: Path, name: str, where: str) -> str:
    """``name``, a stage directory of ``grid.json``, if it lies inside the experiment ``out``
    (a relative path without ``..``; ``stages/`` itself may be a link to another disk); else
    ``ValueError``."""
    path = Path(name)
    inside = not path.is_absolute() and ".." not in path.parts and bool(path.parts)
    if not inside:
        raise ValueError(f"{where}: stage directory {name!r} lies outside the experiment "
                         f"{out}; a report is built only from the experiment's own stages")
    return name


def known_tasks(tasks: list, where: str, known: frozenset[str] = frozenset()) -> list:
    """``tasks`` if each is in ``known`` (the experiment's own: ``experiment.yaml``'s tasks, or
    the grid's) or a registered terrain's name; else ``ValueError`` naming it. A terrain of a
    plugin that is not installed where the report is made is known through the experiment's
    config."""
    from plaid.physics.terrain import terrain_names

    for task in tasks:
        if not isinstance(task, str):
            raise ValueError(f"{where}: a task is a terrain's name, got {task!r}")
        if task not in known and task not in terrain_names():
            raise ValueError(f"{where}: unknown task {task!r}: not a terrain of this experiment "
                             f"or a registered one ({', '.join(terrain_names())})")
    return tasks


def config_tasks(out: Path) -> frozenset[str]:
    """The tasks that ``out/experiment.yaml`` names (its curriculum and blind tasks), read as
    plain data; none where it is missing or unreadable."""
    from plaid.config import ConfigError, read_yaml

    try:
        data = read_yaml(out / "experiment.yaml") if (out / "experiment.yaml").is_file() else {}
    except ConfigError:
        return frozenset()
    if not isinstance(data, dict):
        return frozenset()
    names = [t for key in ("tasks", "blind_tasks") for t in (data.get(key) or [])
             if isinstance(data.get(key), list)]
    return frozenset(t for t in names if isinstance(t, str))


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _check_fields(data: dict, where: str, fields, ok, allowed: str) -> None:
    for field in fields:
        if field in data and data[field] is not None and not ok(data[field]):
            raise ValueError(f"{where}: {field} must be {allowed}, got {data[field]!r}")


def check_result(data: Any, where: str, known: frozenset[str] = frozenset()) -> dict:
    """``data``, a stage's ``result.json``, if its scores and minutes are valid measurements:
    fractions in [0, 1], finite numbers, per-episode lists of numbers or booleans, tasks that
    are terrains, minutes in [0, :data:`MAX_MINUTES`]; else ``ValueError`` naming the field."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: a result is a JSON object, got {type(data).__name__}")
    scores = data.get("scores", {})
    if not isinstance(scores, dict):
        raise ValueError(f"{where}: 'scores' must map tasks to their scores, got {scores!r}")
    known_tasks(list(scores), f"{where} scores", known)
    for task, measured in scores.items():
        at = f"{where} scores.{task}"
        if not isinstance(measured, dict):
            raise ValueError(f"{at}: must be an object of measurements, got {measured!r}")
        _check_fields(measured, at, FRACTIONS, lambda v: _number(v) and 0 <= v <= 1,
                      "a number in [0, 1]")
        _check_fields(measured, at, NUMBERS, _number, "a finite number")
        _check_fields(measured, at, ("episodes",),
                      lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1,
                      "an integer >= 1")
        _check_fields(measured, at, ("success_ci", "fall_rate_ci"),
                      lambda v: isinstance(v, list) and len(v) == 2
                      and all(_number(x) and 0 <= x <= 1 for x in v),
                      "two numbers in [0, 1]")
        for name, kind in LISTS.items():
            ok = _number if kind == "number" else (lambda v: isinstance(v, bool))
            _check_fields(measured, at, (name,),
                          lambda v, ok=ok: isinstance(v, list) and all(map(ok, v)),
                          f"a list of {kind}s")
    summary = data.get("summary", {})
    if not isinstance(summary, dict):
        raise ValueError(f"{where}: 'summary' must be an object, got {summary!r}")
    for field in ("best_success", "best_score"):  # plaid before 0.1.0 wrote -Infinity for
        if summary.get(field) == -math.inf:        # "no evaluation", which is now null
            summary[field] = None
    _check_fields(summary, f"{where} summary", ("success", "fall_rate", "best_success"),
                  lambda v: _number(v) and 0 <= v <= 1, "a number in [0, 1]")
    _check_fields(summary, f"{where} summary", ("distance", "score", "best_score"), _number,
                  "a finite number")
    in_range = (lambda v: _number(v) and 0 <= v <= MAX_MINUTES)
    _check_fields(data, where, MINUTES, in_range, f"minutes in [0, {MAX_MINUTES:g}]")
    _check_fields(summary, f"{where} summary", ("minutes",), in_range,
                  f"minutes in [0, {MAX_MINUTES:g}]")
    _check_fields(summary, f"{where} summary", ("steps",),
                  lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0,
                  "an integer >= 0")
    return data
