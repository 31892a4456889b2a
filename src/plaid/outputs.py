"""What a command may write over: a new file, or one that plaid made and nobody changed since.

The files that ``plot``, ``render``, ``report --dest``, ``export`` and ``demo`` write are
*outputs*. Each one written through :func:`output_path` is recorded, with its SHA-256, in the
hidden ``.plaid-outputs.json`` of its folder. Before a command writes, :func:`check_outputs`
refuses:

* always, even with ``--force``: a file of a training run or an experiment (``config.yaml``,
  ``progress.csv``, ``checkpoints/`` ...), which would break the run, and a directory;
* without ``--force``: an existing file that is not an unchanged output of plaid.

    check_outputs([out / "curves.png"], force=False)   # OutputError if it may not be written
    with output_path(out / "curves.png") as tmp:       # atomic, then recorded as plaid's
        fig.savefig(tmp, format="png")
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from plaid.io import atomic_path, atomic_write_text

RECORD = ".plaid-outputs.json"
"""The file, in each folder that holds outputs, naming them with their SHA-256."""
RUN_FILES = ("config.yaml", "progress.csv", "eval.csv", "result.json", "checkpoints", "tb")
"""What a training run's directory holds (a directory with ``config.yaml`` and
``checkpoints/`` or ``progress.csv``): none of it is ever an output."""
EXPERIMENT_FILES = ("experiment.yaml", "grid.json", "stages")
"""What an experiment's directory (one with ``grid.json`` and ``experiment.yaml``) holds."""


class OutputError(ValueError):
    """A command was asked to write where it may not; the message says what to do instead."""


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _record(folder: Path) -> dict[str, str]:
    try:
        data = json.loads((folder / RECORD).read_text())
    except (OSError, ValueError):
        return {}
    return {k: v for k, v in data.items() if isinstance(k, str) and isinstance(v, str)} \
        if isinstance(data, dict) else {}


def is_output(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a file that plaid wrote as an output and that is unchanged since."""
    path = Path(path)
    digest = _record(path.parent).get(path.name)
    return digest is not None and path.is_file() and _sha256(path) == digest


def is_run_dir(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds a training run: its ``config.yaml`` beside ``checkpoints/`` or
    ``progress.csv``."""
    folder = Path(folder)
    return (folder / "config.yaml").is_file() and (
        (folder / "checkpoints").is_dir() or (folder / "progress.csv").is_file())


def run_file(path: str | os.PathLike) -> Path | None:
    """The training run or experiment directory that ``path`` is one of the own files of (or
    lies inside one of), or None."""
    path = Path(os.path.abspath(path))
    for folder in path.parents:
        first = path.relative_to(folder).parts[0]
        run = is_run_dir(folder)
        experiment = (folder / "grid.json").is_file() and (folder / "experiment.yaml").is_file()
        if (run and first in RUN_FILES) or (experiment and first in EXPERIMENT_FILES):
            return folder
    return None


def check_outputs(paths: Iterable[str | os.PathLike], force: bool = False,
                  flag: str = "--out") -> None:
    """Before a command writes ``paths``: ``OutputError`` for a directory, for a run's or an
    experiment's own file (whatever ``force`` says), and, unless ``force``, for an existing file
    that is not an unchanged output of plaid (:func:`is_output`)."""
    for path in map(Path, paths):
        owner = run_file(path)
        if owner is not None:
            raise OutputError(f"{flag}: {path} belongs to the run or experiment in {owner}; "
                              f"plaid never writes over them, give another path")
        if path.is_dir():
            raise OutputError(f"{flag}: {path} is a directory; give the file to write")
        if path.exists() and not force and not is_output(path):
            raise OutputError(f"{flag}: {path} exists and plaid did not write it (or it was "
                              f"changed since); give another path, or --force to replace it")


@contextmanager
def output_path(path: str | os.PathLike) -> Iterator[Path]:
    """:func:`plaid.io.atomic_path` for an output: once ``path`` is complete, it is recorded in
    its folder's :data:`RECORD` as plaid's, so that a later command may write over it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        yield tmp
    record = _record(path.parent)
    record[path.name] = _sha256(path)
    atomic_write_text(path.parent / RECORD, json.dumps(record, indent=1, sort_keys=True) + "\n")


def write_output_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, recorded as an output."""
    with output_path(path) as tmp:
        Path(tmp).write_text(text)
    return Path(path)
