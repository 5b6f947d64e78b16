"""A run's metric records: each iteration's (``iteration_record``) appended to ``metrics.jsonl`` in every run and
sent to TorchRL's logger behind ``logger=csv|wandb|tensorboard``, and the run's summary."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from dexvip.errors import UserError
from dexvip.training.episodes import episode_stats, per_object_rates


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


def iteration_record(batch, losses: dict, frames: int, iteration: int, elapsed: float, collect_seconds: float,
                     update_seconds: float, success_window: int, object_names) -> dict[str, Any]:
    """The record of one iteration: the run's ``frames`` and ``iteration`` after it and its training seconds
    so far (``elapsed``), the speed of this batch (frames per second of collection and update), its completed
    episodes' rates (overall and per object, ``object_names`` in the env's order; success over the last
    ``success_window`` steps) and mean reward terms, its per-step flags, and the update's ``losses``."""
    stats = episode_stats(batch, window=success_window)
    n = len(stats)
    nxt = batch["next"]
    record = {
        "frames": frames,
        "iteration": iteration,
        "wall_seconds": elapsed,
        "fps": batch.numel() / (collect_seconds + update_seconds),
        "collect_fps": batch.numel() / collect_seconds,
        "episodes": n,
        "episode_reward": float(stats.reward.mean()) if n else float("nan"),
        "success_rate": float(stats.success.mean()) if n else 0.0,
        "lift_rate": float(stats.lifted.mean()) if n else 0.0,
        **per_object_rates(stats, object_names),
        "grasp_step_rate": float(nxt["grasped"].float().mean()),
        "touch_fraction": float(nxt["touch_fraction"].mean()),
        **({"noise_scale": float(nxt["noise_scale"].mean())} if "noise_scale" in nxt.keys() else {}),
        "diverged_episodes": int(stats.diverged.sum()),
        **losses,
    }
    for name, values in stats.terms.items():
        record[f"reward_{name}"] = float(values.mean()) if n else float("nan")
    return record


def run_summary(history: list[dict[str, Any]], frames: int, complete: bool, elapsed: float) -> dict[str, Any]:
    """The run's summary: its frames, whether it is complete, its training seconds, and the mean rates, reward
    and speed of the last 5 iterations of ``history`` (NaN without any)."""
    recent = history[-5:]
    mean = lambda key: float(np.mean([r[key] for r in recent])) if recent else float("nan")  # noqa: E731
    return {
        "frames": frames,
        "complete": complete,
        "wall_seconds": elapsed,
        "success_rate": mean("success_rate"),
        "lift_rate": mean("lift_rate"),
        "episode_reward": mean("episode_reward"),
        "fps": mean("fps"),
    }
