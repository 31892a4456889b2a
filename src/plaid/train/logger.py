"""Run logs: a CSV row per update, a CSV row per evaluation, and TensorBoard event files.

On resume, rows written after the checkpoint being resumed are dropped (and TensorBoard's
``purge_step`` does the same for its events past the checkpoint's step), so a killed and resumed run has one clean log.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from plaid.io import atomic_path


class CsvLog:
    def __init__(self, path: Path, resume_step: int | None):
        self.path = path
        self.columns: list[str] | None = None
        if resume_step is not None and path.exists():
            with path.open(newline="") as f:
                rows = list(csv.DictReader(f))
            keep = [r for r in rows if float(r.get("steps") or 0) <= resume_step]
            if rows:
                self.columns = list(rows[0].keys())
            with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
                if self.columns:
                    writer = csv.DictWriter(f, self.columns)
                    writer.writeheader()
                    writer.writerows(keep)
        elif path.exists():
            path.unlink()

    def write(self, row: dict[str, Any]) -> None:
        new = self.columns is None
        if new:
            self.columns = list(row.keys())
        with self.path.open("a", newline="") as f:
            writer = csv.DictWriter(f, self.columns, extrasaction="ignore", restval="")
            if new:
                writer.writeheader()
            writer.writerow({k: _fmt(v) for k, v in row.items()})


def _fmt(v: Any) -> Any:
    return f"{v:.6g}" if isinstance(v, float) else v


class RunLogger:
    """``progress.csv``, ``eval.csv`` and ``tb/`` in the run directory."""

    def __init__(self, out_dir: Path, resume_step: int | None = None, tensorboard: bool = True):
        out_dir.mkdir(parents=True, exist_ok=True)
        self.progress = CsvLog(out_dir / "progress.csv", resume_step)
        self.evals = CsvLog(out_dir / "eval.csv", resume_step)
        self.tb = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            # events at steps after the checkpoint's are dropped; its own step was logged before it
            purge = None if resume_step is None else resume_step + 1
            self.tb = SummaryWriter(str(out_dir / "tb"), purge_step=purge)

    def log(self, row: dict[str, Any], stream: str = "train") -> None:
        (self.progress if stream == "train" else self.evals).write(row)
        if self.tb is not None:
            step = int(row["steps"])
            for k, v in row.items():
                if k != "steps" and isinstance(v, (int, float)):
                    self.tb.add_scalar(f"{stream}/{k}", v, step)

    def close(self) -> None:
        if self.tb is not None:
            self.tb.flush()
            self.tb.close()
