"""A run's ``metrics.csv`` and TorchRL loggers (CSV scalars under ``log/``, TensorBoard events under ``tb/``),
continued without duplicates.

A run killed after its last checkpoint has logged iterations that its resumed run logs again. The CSV scalar files
drop their rows past the checkpoint's iteration; TensorBoard is told to purge the events from the next iteration on
(``SummaryWriter(purge_step=...)``), so both show each iteration once, as ``metrics.csv`` does.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

from torchrl.record.loggers import Logger
from torchrl.record.loggers.csv import CSVLogger
from torchrl.record.loggers.tensorboard import TensorboardLogger


class _PurgingTensorboardLogger(TensorboardLogger):
    """TorchRL's TensorBoard logger whose writer discards earlier events at and after ``purge_step``."""

    def __init__(self, exp_name: str, log_dir: str, purge_step: int | None) -> None:
        self._purge_step = purge_step
        super().__init__(exp_name=exp_name, log_dir=log_dir)

    def _create_experiment(self):
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(log_dir=os.path.join(self.log_dir, self.exp_name), purge_step=self._purge_step)


def truncate_scalar_csv(path: Path, last_step: int) -> int:
    """Drop the ``step,value`` rows of a TorchRL scalar file whose step is past ``last_step``; returns how many."""
    lines = path.read_text().splitlines(keepends=True)
    kept = [ln for ln in lines if not ln.split(",", 1)[0].strip().isdigit() or int(ln.split(",", 1)[0]) <= last_step]
    if len(kept) != len(lines):
        tmp = path.with_suffix(".csv.tmp")
        tmp.write_text("".join(kept))
        tmp.replace(path)
    return len(lines) - len(kept)


def run_loggers(out: Path, iteration: int) -> list[Logger]:
    """CSV and TensorBoard loggers for the run in ``out`` that continues after ``iteration`` (0: a fresh run)."""
    for path in sorted((out / "log" / "scalars").glob("*.csv")):
        truncate_scalar_csv(path, iteration)
    return [CSVLogger("log", log_dir=str(out)),
            _PurgingTensorboardLogger("tb", log_dir=str(out), purge_step=iteration + 1 if iteration > 0 else None)]


def continue_metrics_csv(path: Path, fields: tuple[str, ...], iteration: int) -> tuple[str, ...]:
    """Make a resumed run's ``metrics.csv`` continue its checkpoint at ``iteration``; returns the columns to write.

    Rows past ``iteration`` (a killed run wrote them after its last checkpoint; the resumed run writes them again)
    are dropped, and a file with other columns (an older version) is rewritten with ``fields`` plus its own extra
    columns (old rows: nan). A missing file is left alone.
    """
    if not path.exists():
        return fields
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        old, rows = tuple(reader.fieldnames or ()), list(reader)
    kept = [r for r in rows if not r.get("iteration", "").isdigit() or int(r["iteration"]) <= iteration]
    if old == fields and len(kept) == len(rows):
        return fields
    fields = fields + tuple(k for k in old if k not in fields)
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows({k: r.get(k, "nan") for k in fields} for r in kept)
    tmp.replace(path)
    return fields
