"""Shared output of the benchmark scripts: one JSON line, or an aligned table for people; and
a timer for the parts of a run."""

from __future__ import annotations

import json
import time
from typing import Callable


def emit(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result), flush=True)
        return
    width = max(len(k) for k in result)
    for key, value in result.items():
        print(f"{key:>{width}}: {value}")


def timed(seconds: dict[str, float], name: str, fn: Callable) -> Callable:
    """``fn``, adding the wall clock of each of its calls to ``seconds[name]``."""
    def call(*args, **kwargs):
        start = time.perf_counter()
        out = fn(*args, **kwargs)
        seconds[name] += time.perf_counter() - start
        return out
    return call
