"""Train a grasping policy with PPO: ``python -m dexvip.train [overrides]``.

Every component is a Hydra config group (``conf/``). This is the Hydra entry point: it describes the run, trains
it with :class:`dexvip.training.loop.Trainer` (the loop and its parts: :mod:`dexvip.training`), evaluates it
and writes its ``summary.json``.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported; worker processes inherit it

import json
import logging
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dexvip.cli import run_hydra
from dexvip.config import register_configs
from dexvip.errors import UserError
from dexvip.training.cluster import start_resource_tracker_deaf_to_requeue, under_scheduler
from dexvip.training.loop import Trainer
from dexvip.training.run_header import describe_run, log_run_header
from dexvip.warning_filters import ignore_unavoidable_warnings

# At import: a spawned collector process imports this module (as __mp_main__) before TorchRL's collectors.
ignore_unavoidable_warnings()

log = logging.getLogger("dexvip.train")


def run(cfg: DictConfig) -> float:
    """One training run in Hydra's run (or sweep job) directory; returns the final success rate."""
    try:
        return _run(cfg)
    except UserError as error:
        raise SystemExit(f"error: {error}") from None


def _run(cfg: DictConfig) -> float:
    if under_scheduler():
        start_resource_tracker_deaf_to_requeue()
    hydra = HydraConfig.get()
    run_dir = Path(hydra.runtime.output_dir)
    run = describe_run(cfg, hydra.runtime.choices.get("experiment"), hydra.overrides.task)
    log_run_header(run)
    summary_path = run_dir / "summary.json"
    previous = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    finished = previous.get("complete", previous.get("frames", 0) >= cfg.collector.total_frames)
    if cfg.resume and finished and "evaluation" in previous:
        # A resumed sweep job that finished and was evaluated before: nothing to redo. Its summary is enough, so
        # a sweep restored from its archive (bench/sweep_archive.sh, without checkpoints) skips the job too.
        print(f"train summary: run already complete and evaluated ({summary_path})")
        return previous["success_rate"]
    trainer = Trainer(cfg, run_dir)
    try:
        summary = {"run": run, **trainer.train()}
        if cfg.eval.after_training and trainer.complete:
            from dexvip.evaluation.runs import evaluate_trainer

            summary["evaluation"] = evaluate_trainer(trainer, cfg.eval.after_training_episodes_per_object)
    finally:
        trainer.close()
    summary_path.write_text(json.dumps(summary, indent=2))
    log.info("summary: %s", summary)
    print(f"train summary: frames={summary['frames']} success_rate={summary['success_rate']:.3f} "
          f"lift_rate={summary['lift_rate']:.3f} fps={summary['fps']:.0f} run_dir={run_dir}")
    if trainer.stop_signal is not None:
        # The shell's status for a program ended by a signal: a multirun stops here too, its later jobs unstarted.
        print(f"interrupted by signal {trainer.stop_signal} at {trainer.frames} frames: checkpoint written, "
              f"resume=true continues it")
        raise SystemExit(128 + trainer.stop_signal)
    return summary["success_rate"]


def main() -> None:
    register_configs()
    # ``run`` by its importable name, not as ``__main__.run`` (``python -m dexvip.train``): a submitit job
    # unpickles its task by reference then, importing this module and its warning filters, instead of a copy
    # of ``__main__``'s functions and classes pickled by value.
    from dexvip.train import run as task

    run_hydra("config", task)


if __name__ == "__main__":
    main()
