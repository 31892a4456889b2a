"""Checkpoints: complete, atomic, and safe to load.

A checkpoint is one ``torch.save`` file of plain data (tensors, numbers, strings, lists, dicts):
the networks' architectures as dicts and their weights, the optimiser, the observation
normalisers (inside the networks' weights), counters and random-generator states. It is written
atomically (:mod:`plaid.io`: a temporary file beside its target, renamed over it), so a crash
never leaves a half-written checkpoint; it is read with ``torch.load(weights_only=True)``, so
loading never runs code.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import torch

from plaid.io import atomic_write

FORMAT = "plaid-checkpoint"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint that is missing, unreadable, or not what the caller needs."""


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> Path:
    data = {"format": FORMAT, "version": VERSION, **payload}
    return atomic_write(path, lambda f: torch.save(data, f))


def load_checkpoint(path: str | Path, require: tuple[str, ...] = ()) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint`; never executes code from it."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path} is empty (0 bytes), not a plaid checkpoint")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # truncated, corrupt, or holding objects that are not plain data
        raise CheckpointError(f"{path} is not a readable plaid checkpoint "
                              f"({_one_line(err)})") from err
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a plaid checkpoint")
    if data.get("version") != VERSION:
        raise CheckpointError(f"{path} has checkpoint version {data.get('version')}, "
                              f"this plaid reads version {VERSION}")
    missing = [k for k in require if k not in data]
    if missing:
        raise CheckpointError(f"{path} lacks {', '.join(missing)}")
    return data


def _one_line(err: BaseException) -> str:
    """The whole of an error's message on one line (torch's span several, with colour codes)."""
    message = " ".join(re.sub(r"\x1b\[[0-9;]*m", "", str(err)).split())
    return f"{type(err).__name__}: {message}" if message else type(err).__name__


WHICH = ("best", "latest")
"""The checkpoints of a run directory: the best training evaluation's, and the last one."""


def resolve(path: str | Path, which: str = "best") -> Path:
    """A checkpoint file from a run directory (its ``best`` or ``latest``) or a file path.
    ``best`` of a run that has none yet (stopped before its first evaluation) is its
    ``latest``; ``latest`` is only ever ``latest``."""
    if which not in WHICH:
        raise CheckpointError(f"which must be one of {', '.join(WHICH)}, got {which!r}")
    path = Path(path)
    if path.is_dir():
        for name in dict.fromkeys((which, "latest")):
            candidate = path / "checkpoints" / f"{name}.pt"
            if candidate.is_file():
                return candidate
        raise CheckpointError(f"run directory {path} has no checkpoints/{which}.pt")
    return path
