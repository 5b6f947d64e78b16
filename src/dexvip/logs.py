"""Run logs: TorchRL's loggers behind ``logger=csv|wandb|tensorboard``, plus ``metrics.jsonl`` in every run."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from dexvip.errors import UserError


class MetricsLog:
    """One JSON object per log step, appended to ``<run>/metrics.jsonl`` and sent to the TorchRL logger."""

    def __init__(self, run_dir: Path, logger_cfg, run_name: str):
        self.path = run_dir / "metrics.jsonl"
        self._logger = make_logger(logger_cfg, run_dir, run_name)

    def drop_after(self, frames: int) -> None:
        """Drop the records logged after ``frames`` frames, and a torn line: a run resumed from its checkpoint
        at ``frames`` logs them again. The file is replaced in one step, so a kill meanwhile keeps the old one."""
        if not self.path.exists():
            return
        kept = []
        for line in self.path.read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if record["frames"] <= frames:
                kept.append(line + "\n")
        partial = self.path.with_name(self.path.name + ".partial")
        partial.write_text("".join(kept))
        os.replace(partial, self.path)

    def write(self, record: dict[str, Any]) -> None:
        clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in record.items()}
        with self.path.open("a") as handle:
            handle.write(json.dumps(clean) + "\n")
            handle.flush()
        step = int(record["frames"])
        for key, value in record.items():
            if key != "frames" and isinstance(value, (int, float)) and not isinstance(value, bool):
                self._logger.log_scalar(key, float(value), step=step)

    def close(self) -> None:
        finish = getattr(getattr(self._logger, "experiment", None), "finish", None)
        if callable(finish):
            finish()


def read_metrics(path: Path) -> list[dict[str, Any]]:
    """The records of a ``metrics.jsonl`` (a torn last line, from a killed run, is skipped)."""
    records = []
    for line in Path(path).read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def make_logger(logger_cfg, run_dir: Path, run_name: str):
    backend = logger_cfg.backend
    if backend == "csv":
        from torchrl.record.loggers.csv import CSVLogger

        return CSVLogger(exp_name=run_name, log_dir=str(run_dir / "logs"))
    if backend == "wandb":
        from torchrl.record.loggers.wandb import WandbLogger

        # mode= through the kwargs, not offline=True: that sets WANDB_MODE for the whole process and later
        # jobs of a multirun would inherit it.
        return WandbLogger(
            exp_name=run_name, save_dir=str(run_dir), project=logger_cfg.project, mode=logger_cfg.wandb_mode
        )
    if backend == "tensorboard":
        try:
            from torchrl.record.loggers.tensorboard import TensorboardLogger

            return TensorboardLogger(exp_name=run_name, log_dir=str(run_dir / "logs"))
        except ImportError as error:
            raise UserError("logger=tensorboard needs tensorboard: pip install -e '.[tensorboard]'") from error
    raise UserError(f"logger.backend: unknown backend '{backend}' (csv, wandb, tensorboard)")
