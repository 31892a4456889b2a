"""Where a result was computed: the machine, the libraries and the plaid commit.

    machine()   # {"cpu": "AMD EPYC 7B13", "cores": 2, "python": "3.11.9", "torch": "2.13.0",
                #  "mujoco": "4.0.0", "plaid": "0.1.0", "commit": "f6044f1...", "dirty": False}

A stage's ``result.json`` carries it (``plaid.experiment.stage``), so that a results file says
which CPU and which code gave each number. Floating-point results depend on the CPU's kind
(``update_dtype: auto`` is bfloat16 where the CPU multiplies it natively), and the commit names
the code; ``dirty`` says whether the checkout had changes that no commit holds.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what the platform reports)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                             timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def source_commit(root: Path | None = None) -> tuple[str | None, bool | None]:
    """The commit of the git checkout that holds plaid's source (``root``: that checkout's
    top), and whether its tracked files differ from it; ``(None, None)`` for an installed
    wheel, or where git is missing."""
    root = root or Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None, None
    commit = _git(root, "rev-parse", "HEAD")
    if not commit:
        return None, None
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return commit, (None if status is None else bool(status))


@functools.lru_cache(maxsize=1)
def machine() -> dict[str, object]:
    """This process's machine, libraries and plaid commit (see the module's docstring)."""
    commit, dirty = source_commit()
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "python": platform.python_version(),
            "torch": _version("torch"), "mujoco": _version("mujoco"),
            "plaid": _version("plaid"), "commit": commit, "dirty": dirty}
