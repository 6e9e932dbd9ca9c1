"""Metrics to TensorBoard and to a CSV file in the run folder.

The CSV is in long form (`step,name,value,wall_time`, one metric per row), so train,
loss and eval metrics logged at different steps share one file that plots and
spreadsheets can filter by name. On resume, rows after the checkpoint's step are dropped
(and TensorBoard is told to purge them) so the curves have no duplicated segment.
"""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

from hybrid_agents.training.checkpoint import atomic_write_text

CSV_NAME = "metrics.csv"
CSV_HEADER = ("step", "name", "value", "wall_time")


class MetricLogger:
    """`log(step, {"train/return": ...})` writes every metric to TensorBoard and the CSV."""

    def __init__(
        self, run_dir: str | Path, tensorboard: bool = True, resume_step: int | None = None
    ) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.run_dir / CSV_NAME
        if resume_step is not None and self.csv_path.exists():
            self._truncate_csv(resume_step)
        new_file = not self.csv_path.exists()
        self._csv_file = open(self.csv_path, "a", newline="")
        self._csv = csv.writer(self._csv_file)
        if new_file:
            self._csv.writerow(CSV_HEADER)
        self._tb = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self._tb = SummaryWriter(str(self.run_dir), purge_step=resume_step)

    def _truncate_csv(self, step: int) -> None:
        with open(self.csv_path, newline="") as f:
            rows = list(csv.reader(f))
        kept = [rows[0]] + [row for row in rows[1:] if row and int(row[0]) <= step]
        lines = [",".join(row) for row in kept]
        atomic_write_text(self.csv_path, "\n".join(lines) + "\n")

    def log(self, step: int, metrics: dict[str, float]) -> None:
        now = time.time()
        for name, value in metrics.items():
            value = float(value)
            self._csv.writerow((step, name, repr(value), f"{now:.3f}"))
            if self._tb is not None and not math.isnan(value):
                self._tb.add_scalar(name, value, step)
        self._csv_file.flush()

    def log_text(self, tag: str, text: str) -> None:
        if self._tb is not None:
            self._tb.add_text(tag, text)

    def close(self) -> None:
        self._csv_file.close()
        if self._tb is not None:
            self._tb.close()


def read_metrics(csv_path: str | Path) -> dict[str, tuple[list[int], list[float]]]:
    """name -> (steps, values) from a metrics CSV."""
    series: dict[str, tuple[list[int], list[float]]] = {}
    with open(csv_path, newline="") as f:
        for row in csv.DictReader(f):
            steps, values = series.setdefault(row["name"], ([], []))
            steps.append(int(row["step"]))
            values.append(float(row["value"]))
    return series
