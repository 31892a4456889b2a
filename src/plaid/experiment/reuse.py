"""Stages another experiment has already trained, taken instead of trained again:
``plaid experiment CONFIG --out DIR --reuse OTHER``.

A stage's directory name, ``<name>-s<seed>-<key>``, says what it computes (its key hashes its
effective config and those of the stages it starts from and learns from), so a finished stage
of ``OTHER/stages`` with the name of a stage of this grid is that stage. :func:`reuse_stages`
links its files into ``DIR/stages`` (hard links where the file system allows, copies where it
does not) before the grid runs, so the grid finds it done; its ``result.json`` keeps the
provenance and minutes of the run that made it. Later writes into the copy (the scores a
stage gets at the end) replace files atomically, never through a link, so ``OTHER`` is left
as it was. The paper's experiment (the ``compare`` preset) takes PLAiD's chains from a run of
the ``plaid`` preset this way.

    reuse_stages(grid, Path("out/plaid"))   # -> names of the stage directories taken
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from plaid.config import ConfigError
from plaid.experiment.grid import Grid


def reusable(grid: Grid, source: str | os.PathLike) -> list[Path]:
    """The finished stage directories of ``source/stages`` (each with its ``result.json`` and
    its checkpoints, which the stages after it start from) that ``grid`` has a stage of, and
    does not hold yet; ``ConfigError`` where ``source`` is not an experiment directory, is
    ``grid.out`` itself, or holds no checkpoints (``plaid publish``'s results)."""
    source = Path(source)
    stages = source / "stages"
    if not stages.is_dir():
        raise ConfigError(f"--reuse {source}: not an experiment directory (no stages/)")
    if source.resolve() == grid.out.resolve():
        raise ConfigError(f"--reuse {source} is --out itself; name another experiment")
    names = dict.fromkeys(job.dir.name for job in grid.jobs)
    finished = [stages / name for name in names if (stages / name / "result.json").is_file()]
    if finished and not any((d / "checkpoints" / "best.pt").is_file() for d in finished):
        raise ConfigError(f"--reuse {source}: its stages have no checkpoints (published "
                          f"results?); reuse an experiment directory that trained them")
    return [d for d in finished if (d / "checkpoints" / "best.pt").is_file()
            and not (grid.out / "stages" / d.name).exists()]


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:  # another file system, or one without hard links
        shutil.copy2(src, dst)


def reuse_stages(grid: Grid, source: str | os.PathLike) -> list[str]:
    """Link every :func:`reusable` stage of ``source`` into ``grid.out/stages``, each whole or
    not at all (into a temporary name, then renamed); returns their directory names."""
    taken = []
    for src in reusable(grid, source):
        dst = grid.out / "stages" / src.name
        tmp = dst.with_name(f".{src.name}.reuse")
        shutil.rmtree(tmp, ignore_errors=True)
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(src, tmp, copy_function=_link_or_copy)
        os.replace(tmp, dst)
        taken.append(src.name)
    return taken
