"""What every ``plaid`` command shares: the parser class, the error line, the argument types
and flags used by more than one command, and a run directory moved aside (``plaid train
--force``, ``plaid demo``).

A bad input is one line on stderr, ``plaid <command>: error: <what and where>``, and exit code 2,
before any work starts: :func:`fail` for the errors a handler finds, :class:`Parser` for those
argparse finds (it prints that one line, not the usage block).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

from plaid.limits import MAX_SEED


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, pointing at ``--help`` for the usage."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {_one_line(message)} (see {self.prog} --help)\n")


def fail(command: str, message: str) -> int:
    """Print ``plaid <command>: error: <message>`` on one line to stderr; returns exit code 2."""
    print(f"plaid {command}: error: {_one_line(message)}", file=sys.stderr)
    return 2


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


def add_no_progress(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bars (for logs and scripts)")


def finite_positive(number: type, at_most: float | None = None, zero: bool = False):
    """An argparse type: a ``number`` (int or float) that is finite and > 0 (>= 0 with
    ``zero``), and at most ``at_most`` where given (a bound of :mod:`plaid.limits`)."""

    def parse(text: str):
        try:
            value = number(text)
        except ValueError:
            what = "an integer" if number is int else "a number"
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not zero):
            raise argparse.ArgumentTypeError(
                f"must be a finite number {'>=' if zero else '>'} 0, got {text!r}")
        if at_most is not None and value > at_most:
            raise argparse.ArgumentTypeError(f"must be at most {at_most:,} (plaid's bound, "
                                             f"docs/LIMITS.md), got {text!r}")
        return value

    parse.__name__ = number.__name__  # argparse names the type in its messages
    return parse


def seed_number(text: str) -> int:
    """An argparse type for ``--seed``: an integer in [0, :data:`plaid.limits.MAX_SEED`]."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"a seed must be an integer in [0, {MAX_SEED}], "
                                         f"got {text!r}")
    return value


seed_number.__name__ = "seed"


def out_dir_problem(path: Path) -> str | None:
    """Why ``path`` cannot be (or become) an output directory, or None when it can: it is an
    existing file, a path through a file, or a place where this user cannot write. Creates
    nothing (it writes and removes one temporary file in the nearest existing folder)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        return f"{path} is a file, not a directory"
    existing = path
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        return f"{path}: {existing} is a file, not a directory"
    try:  # os.access is not enough: root passes it, and it ignores read-only file systems
        fd, tmp = tempfile.mkstemp(prefix=".plaid-write-check-", dir=existing)
    except OSError as err:
        return f"{path}: cannot write in {existing} ({err.strerror or err})"
    os.close(fd)
    os.unlink(tmp)
    return None


def out_dir(text: str) -> Path:
    """An argparse type for ``--out DIR``: a directory that exists or can be made, writable
    (not the empty string, which would mean the current directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("is empty; name a directory (. for this one)")
    problem = out_dir_problem(Path(text))
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return Path(text)


out_dir.__name__ = "directory"
