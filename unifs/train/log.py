"""train_log.csv: one row per logged step; on resume, rows past the checkpoint are dropped.
With train.tensorboard the same rows go to TensorBoard events beside it (tags train/<column>)."""
from __future__ import annotations

import csv
from pathlib import Path

from unifs.atomic import atomic_write_text
from unifs.run_dirs import tensorboard_writer


class TrainLog:
    def __init__(self, path: Path, resume_step: int, tensorboard: bool = False):
        self.path = path
        self.fields: list[str] | None = None
        self.events = tensorboard_writer(path.parent, purge_step=resume_step + 1 if resume_step else None) \
            if tensorboard else None
        if path.is_file():
            self._truncate(resume_step)

    def _truncate(self, step: int) -> None:
        with open(self.path, newline="") as f:
            rows = list(csv.reader(f))
        if not rows:
            return
        header, body = rows[0], [r for r in rows[1:] if r and int(r[0]) <= step]
        self.fields = header
        lines = [",".join(header)] + [",".join(r) for r in body]
        atomic_write_text(self.path, "\n".join(lines) + "\n")

    def write(self, row: dict[str, float]) -> None:
        if self.fields is None:
            self.fields = list(row)
            self.path.write_text(",".join(self.fields) + "\n")
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, self.fields, extrasaction="ignore").writerow(
                {k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()}
            )
        if self.events:
            for key, value in row.items():
                if key != "step":
                    self.events.add_scalar(f"train/{key}", value, int(row["step"]))

    def close(self) -> None:
        if self.events:
            self.events.close()
