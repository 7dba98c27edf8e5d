"""What a DQN run reports while it runs: a progress bar, a CSV of metrics, TensorBoard."""

from __future__ import annotations

import csv
import importlib.util
import os
import time
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from qlearn.errors import UserError
from qlearn.progress import bar_console


def tensorboard_installed() -> bool:
    """Whether the optional tensorboard package is there (nothing is imported)."""
    return importlib.util.find_spec("tensorboard") is not None


COLUMNS = ("step", "episode", "return", "length", "epsilon", "lr", "loss", "steps_per_second")


class RunLog:
    """One row per finished episode to CSV (and TensorBoard, when asked); a live bar.

    On resume the CSV keeps only the rows up to the checkpoint's step, so a crash
    between a checkpoint and the next leaves no duplicate rows.
    """

    def __init__(
        self,
        *,
        total_steps: int,
        start_step: int = 0,
        csv_path: str | os.PathLike[str] | None = None,
        tensorboard: str | os.PathLike[str] | None = None,
        progress: bool = True,
        label: str = "DQN",
    ) -> None:
        self.total, self.t0, self.step0 = total_steps, time.perf_counter(), start_step
        self._csv_file: Any = None
        self._writer: Any = None
        if csv_path is not None:
            path = Path(csv_path)
            kept: list[list[str]] = []
            if start_step > 0 and path.is_file():
                with path.open(newline="") as f:
                    rows = list(csv.reader(f))
                kept = [r for r in rows[1:] if r and int(r[0]) <= start_step]
            self._csv_file = path.open("w", newline="")
            self._csv = csv.writer(self._csv_file)
            self._csv.writerow(COLUMNS)
            self._csv.writerows(kept)
            self._csv_file.flush()
        if tensorboard is not None:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:
                raise UserError(
                    "--tensorboard needs the tensorboard package: pip install tensorboard"
                ) from None
            self._writer = SummaryWriter(str(tensorboard))
        self._bar: Any = None
        if progress:
            self._bar = Progress(
                TextColumn(label),
                BarColumn(),
                TextColumn("{task.completed:,}/{task.total:,}"),
                TextColumn("{task.fields[rate]} steps/s"),
                TextColumn("return {task.fields[ret]}"),
                TimeRemainingColumn(),
                transient=True,
                console=bar_console(),
            )
            self._bar.start()
            self._task = self._bar.add_task(
                "", total=total_steps, completed=start_step, rate="-", ret="-"
            )
        self.recent: list[float] = []

    def steps_per_second(self, step: int) -> float:
        dt = time.perf_counter() - self.t0
        return (step - self.step0) / dt if dt > 0 else 0.0

    def episode(
        self,
        step: int,
        episode: int,
        ret: float,
        length: int,
        epsilon: float,
        lr: float,
        loss: float,
    ) -> None:
        rate = self.steps_per_second(step)
        self.recent = (self.recent + [ret])[-20:]
        if self._csv_file is not None:
            shown = "" if loss != loss else round(loss, 6)  # NaN before learning starts
            self._csv.writerow(
                [step, episode, ret, length, round(epsilon, 6), lr, shown, round(rate, 1)]
            )
        if self._writer is not None:
            for name, v in (
                ("return", ret),
                ("length", length),
                ("epsilon", epsilon),
                ("loss", loss),
                ("steps_per_second", rate),
            ):
                self._writer.add_scalar(f"dqn/{name}", v, step)

    def tick(self, step: int) -> None:
        if self._bar is not None:
            mean = sum(self.recent) / len(self.recent) if self.recent else float("nan")
            self._bar.update(
                self._task,
                completed=step,
                rate=f"{self.steps_per_second(step):,.0f}",
                ret=f"{mean:.1f}",
            )

    def flush(self) -> None:
        if self._csv_file is not None:
            self._csv_file.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
        if self._csv_file is not None:
            self._csv_file.close()
        if self._writer is not None:
            self._writer.close()
