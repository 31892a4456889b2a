"""The terrains a stage needs that a worker process would lack, sent with the stage.

:func:`plaid.physics.terrain.register_terrain` fills a dict in the process that calls it. A pool
worker (started with spawn) and a Ray worker import plaid afresh: they have the built-in terrains
and those of installed packages' ``plaid.terrains`` entry points, not the ones registered at run
time. So the backends that run stages in other processes send each stage the registrations it
names (:func:`job_terrains`), the worker makes them before the stage runs (:func:`register`),
and a registration that cannot be sent (a lambda, a function defined inside another) is refused
before any stage runs (:func:`check_sendable`), with the route that reaches every worker.
"""

from __future__ import annotations

import sys
from typing import Any, Callable, Iterable

from plaid.config import ConfigError, to_dict
from plaid.experiment.plan import StageJob
from plaid.physics.terrain import PAPER_TERRAINS, TERRAINS, TerrainSpec, register_terrain

ENTRY_POINT_HINT = ("register it through a 'plaid.terrains' entry point of an installed package "
                    "(every worker loads those; see plaid.physics.terrain), or define its "
                    "generator and config at the top level of an importable module")


def _names(value: Any) -> Iterable[str]:
    """Every string in ``value`` (a config's plain dict), keys included."""
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _names(k)
            yield from _names(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _names(v)


def job_terrains(job: StageJob) -> tuple[TerrainSpec, ...]:
    """The registered terrains, besides the built-in ones, that ``job``'s stage names anywhere in
    its training config or among the tasks it is scored on: what its worker must register."""
    names = set(_names(to_dict(job.config))) | set(job.eval_tasks)
    return tuple(spec for name, spec in TERRAINS.items()
                 if name in names and name not in PAPER_TERRAINS)


def register(terrains: Iterable[TerrainSpec]) -> None:
    """In a worker, before its stage runs: make the registrations the stage was sent with."""
    for spec in terrains:
        register_terrain(spec.name, spec.generate, spec.config, spec.at_level, spec.span)


def check_sendable(jobs: Iterable[StageJob], dumps: Callable[[Any], bytes],
                   where: str) -> None:
    """Raise ``ConfigError`` before any work when a terrain a stage of ``jobs`` needs cannot
    be sent to ``where`` (the workers) with ``dumps`` (their pickler)."""
    specs = {spec.name: spec for job in jobs for spec in job_terrains(job)}
    for spec in specs.values():
        try:
            dumps(spec)
        except Exception as err:  # noqa: BLE001 - pickling raises several kinds
            raise ConfigError(f"terrain {spec.name!r} was registered in this process "
                              f"(register_terrain) and cannot be sent to {where} "
                              f"({type(err).__name__}: {err}); {ENTRY_POINT_HINT}") from None


def spawn_dumps(spec: TerrainSpec) -> bytes:
    """What a spawned worker receives of ``spec``: its pickle, refused where it names a
    function or class of a ``__main__`` that the worker cannot import again (an interactive
    session, ``python -c``), which pickles here and fails there."""
    import pickle

    main = sys.modules.get("__main__")
    if getattr(main, "__file__", None) is None:
        for part in (spec.generate, spec.config, spec.at_level, spec.span):
            if getattr(part, "__module__", None) == "__main__":
                raise pickle.PicklingError(f"{part!r} is defined in an interactive __main__")
    return pickle.dumps(spec)
