"""Atomic file writes: a reader sees the old file or the whole new one, never a part.

    atomic_write_text(path, "...")                    # text, UTF-8
    atomic_write_bytes(path, b"...")
    atomic_write(path, lambda f: torch.save(data, f))  # a writer of a binary file object
    with atomic_path(path) as tmp:                     # a library that writes to a path
        fig.savefig(tmp, format="png")

Every write goes to a temporary file beside the target (the same directory, so that the rename
is atomic), which is synced to disk and renamed over the target once it is complete; on any
error (a failed write, Ctrl-C) the temporary file is removed and the old file stays, and an
error of the writer gets a note of the file and the free space on its disk (a full disk makes
``torch.save`` fail with "unexpected pos"). The parent
directory is made if needed. The new file has a file's usual permissions (``0o666`` less the
umask), not the private ``0o600`` of :func:`tempfile.mkstemp`.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


def _temp_affixes(path: Path) -> tuple[str, str]:
    """The prefix and suffix of :func:`atomic_path`'s temporary files for ``path``."""
    return f".{path.stem}.", f".tmp{path.suffix}"


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to, moved into place when the block ends
    without an error. It ends in ``path``'s suffix (``.tmp.png`` for ``x.png``), for writers
    that tell the format from it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    prefix, suffix = _temp_affixes(path)
    fd, name = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _fsync(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException as err:
        tmp.unlink(missing_ok=True)
        if isinstance(err, Exception):  # a writer's own error (torch's says "unexpected pos")
            err.add_note(f"while writing {path} (the old file is kept): "
                         f"{_free_mib(path.parent):,.0f} MiB free on its disk")
        raise


def remove_stale_temps(directory: str | os.PathLike, name: str) -> list[Path]:
    """Remove :func:`atomic_path`'s temporary files for ``directory / name`` that a killed
    process (SIGKILL, a power cut) left behind; for a writer that owns the directory, before
    it writes there again. Returns the paths removed."""
    path = Path(directory) / name
    prefix, suffix = _temp_affixes(path)
    stale = sorted(path.parent.glob(f"{prefix}*{suffix}"))
    for tmp in stale:
        tmp.unlink(missing_ok=True)
    return stale


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> Path:
    """Write ``path`` through ``write(f)``, ``f`` a binary file open for writing; returns the
    path."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    return atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode())


def _free_mib(directory: Path) -> float:
    """Free space of the disk holding ``directory``, in MiB (NaN if it cannot be read)."""
    try:
        return shutil.disk_usage(directory).free / 2**20
    except OSError:
        return float("nan")


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


RUN_FILES = ("config.yaml", "checkpoints", "progress.csv", "eval.csv", "tb")
"""What a training run writes into its directory: one of them there means the directory holds a
run, which ``plaid train`` continues (--resume) or moves aside (--force), never overwrites."""


def set_aside(run_dir: Path) -> Path | None:
    """Move the run ``run_dir`` holds (any of :data:`RUN_FILES`) aside, never over it: where it
    went (:func:`move_aside`), or None when it holds none."""
    if any((run_dir / name).exists() for name in RUN_FILES):
        return move_aside(run_dir)
    return None


def move_aside(out: Path) -> Path:
    """Rename the run directory ``out`` to ``<out>.old-<time>`` beside it (``-2``, ``-3`` ...
    when taken); nothing is deleted. Returns the new path."""
    out = out.resolve()
    if Path.cwd().resolve().is_relative_to(out):
        raise OSError("it is the current directory or holds it")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    aside = out.with_name(f"{out.name}.old-{stamp}")
    n = 1
    while aside.exists():
        n += 1
        aside = out.with_name(f"{out.name}.old-{stamp}-{n}")
    out.rename(aside)
    return aside
